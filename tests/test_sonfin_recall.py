"""dsp.sonfin recall: float64 against a textbook numpy six-layer SONFIN, targets against float64.

Error bound for c3x / ieee32 (first order in the unit u: c3x 2**-23, ieee32 2**-24), with the
float64 intermediates of the textbook reference.  Per-op relative errors: encode (a table or
input word) <= u, ADDF/SUBF <= u, STF <= u, MPYF <= e_m (c3x 2u: both register operands are
truncated to 24-bit mantissas; ieee32 u); exp (21 + |a|) u and recip 5u (docs/arithmetic.md).

    layer 2  |dd_k| <= iw_k (u (|u_j| + |c_k|) + u |u_j - c_k|) + (u + e_m) |d_k|
             |dq_k| <= 2 |d_k| dd_k + (e_m + u) q_k
    layer 3  |ds_i| <= sum_j |dq| + (n + 1) u s_i
             |dD_i| <= |ds_i| + u D_i    (D_i = s_i - s_min; an error in s_min scales every F'_i
                                          by the same factor, which the normalization cancels;
                                          the cap is 1-Lipschitz)
    exp      rF_i = |dD_i| + (21 + D_i) u + u             relative error of the stored F'_i
    sum      rT = sum_i phi_i rF_i + R u
    layer 5  |df_oi| <= ((n + 3) u + e_m) (|a0| + sum_j |a_j x_j|)
    layer 6  |dy_o| <= sum_i phi_i (|f_oi| (rF_i + e_m + R u) + |df_oi|)
                       + |y_o| (rT + 5u + e_m + u)
This neglects the cancellation between the numerator and the sum (so it is safe) and the
O(u**2) terms, which the additive 1e-12 (1 + |y|) covers.
"""

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.sonfin import S_CAP, quantize_network, recall_batch, sonfin_recall
from dsp.sonfin_tables import SonfinNetwork
from host.sonfin import train_sonfin

UNIT = {"c3x": 2.0**-23, "ieee32": 2.0**-24}
E_MUL = {"c3x": 2.0, "ieee32": 1.0}
N_IN, N_RULES, N_OUT, SETS_PER_INPUT = 4, 12, 6, 5


def _network(rng, *, term_prob=0.4, lt=False):
    mf_input = np.repeat(np.arange(N_IN), SETS_PER_INPUT)
    m = len(mf_input)
    rule_mf = np.stack([rng.choice(np.flatnonzero(mf_input == j), N_RULES)
                        for j in range(N_IN)], axis=1)
    mask = np.broadcast_to(rng.random((N_RULES, N_IN)) < term_prob, (N_OUT, N_RULES, N_IN)).copy()
    cons = rng.normal(size=(N_OUT, N_RULES, 1 + N_IN))
    cons[:, :, 1:][~mask] = 0.0
    return SonfinNetwork(mf_input, rng.normal(size=m), rng.uniform(0.4, 1.2, m), rule_mf, cons,
                         mask, tuple(f"c{o}" for o in range(N_OUT)),
                         np.eye(N_IN) + 0.2 * rng.normal(size=(N_IN, N_IN)) if lt else None)


def _textbook(net, X, offset=None, scale=None):
    """The six layers of docs/sonfin.md §1: products of memberships, phi = F / sum F."""
    xs = X if offset is None else (X - offset) * scale
    u = xs if net.lt is None else xs @ net.lt.T
    mu = np.exp(-((u[:, net.mf_input] - net.mf_centre) / net.mf_width) ** 2)
    F = np.prod(mu[:, net.rule_mf], axis=2)
    phi = F / F.sum(axis=1, keepdims=True)
    f = net.consequent[None, :, :, 0] + np.einsum("orj,bj->bor", net.consequent[:, :, 1:], xs)
    return np.einsum("br,bor->bo", phi, f), dict(u=u, phi=phi, f=f, xs=xs)


def _bound(net, X, fmt):
    u_, em = UNIT[fmt], E_MUL[fmt] * UNIT[fmt]
    n, r = net.n_inputs, net.n_rules
    y, inter = _textbook(net, X)
    uu, phi, f = inter["u"], inter["phi"], inter["f"]
    iw, c = 1.0 / net.mf_width, net.mf_centre
    uj = uu[:, net.mf_input]
    d = (uj - c) * iw
    dd = iw * (u_ * (np.abs(uj) + np.abs(c)) + u_ * np.abs(uj - c)) + (u_ + em) * np.abs(d)
    q = d * d
    dq = 2 * np.abs(d) * dd + (em + u_) * q
    s = q[:, net.rule_mf].sum(axis=2)
    ds = dq[:, net.rule_mf].sum(axis=2) + (n + 1) * u_ * s
    D = np.minimum(s - s.min(axis=1, keepdims=True), S_CAP)
    rF = ds + u_ * D + (21 + D) * u_ + u_
    rT = (phi * rF).sum(axis=1) + r * u_
    mag = np.abs(net.consequent[None, :, :, 0]) + np.einsum(
        "orj,bj->bor", np.abs(net.consequent[:, :, 1:]), np.abs(X))
    df = ((n + 3) * u_ + em) * mag
    dy = np.einsum("br,bor->bo", phi, np.abs(f) * (rF + em + r * u_)[:, None, :] + df)
    dy += np.abs(y) * (rT + 5 * u_ + em + u_)[:, None]
    return y, dy + 1e-12 * (1 + np.abs(y))


def _inputs(rng, net, b=64):
    """Patterns near rule centres, so several rules fire and the consequents matter."""
    centres = net.mf_centre[net.rule_mf]                    # (R, n) rule centres
    return centres[rng.integers(0, N_RULES, b)] + 0.5 * rng.normal(size=(b, N_IN))


@pytest.mark.parametrize("lt", [False, True], ids=["plain", "lt"])
def test_sonfin_recall_float64_matches_textbook_six_layers(lt):
    rng = np.random.default_rng(10)
    net = _network(rng, lt=lt)
    X = rng.normal(size=(64, N_IN)) if lt else _inputs(rng, net)
    ar = make_arith("float64")
    got, firing = recall_batch(ar, quantize_network(ar, net), X)
    want, inter = _textbook(net, X)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(firing / firing.sum(axis=1, keepdims=True), inter["phi"],
                               rtol=1e-12, atol=1e-15)
    assert np.all(firing.max(axis=1) == 1.0)


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_sonfin_recall_target_within_derived_bound(fmt):
    rng = np.random.default_rng(11)
    net = _network(rng)
    X = _inputs(rng, net, 128)
    ar = make_arith(fmt)
    got, _ = recall_batch(ar, quantize_network(ar, net), X)
    ref, bound = _bound(net, X, fmt)
    err = np.abs(got - ref)
    assert np.all(err <= bound), f"worst err/bound {np.max(err / bound):.3f}"
    assert np.max(err) > 0                          # the target really is a different arithmetic
    assert not ar.events


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_sonfin_recall_trained_network_target_within_bound_same_decisions(fmt):
    """Trainer -> SonfinNetwork -> target words -> recall: within the bound, same classes."""
    rng = np.random.default_rng(17)
    means = rng.normal(0.0, 3.0, (3, 3))
    X = np.concatenate([m + rng.normal(size=(40, 3)) for m in means])
    y = np.repeat(np.arange(3), 40)
    net, _ = train_sonfin((X - X.mean(0)) / X.std(0), y, labels=("a", "b", "c"),
                          rng=np.random.default_rng(0), epochs=3)
    Xs = (X - X.mean(0)) / X.std(0)
    ar = make_arith(fmt)
    got, _ = recall_batch(ar, quantize_network(ar, net), Xs)
    ref, bound = _bound(net, Xs, fmt)
    assert np.all(np.abs(got - ref) <= bound)
    assert np.array_equal(got.argmax(axis=1), ref.argmax(axis=1)) and not ar.events


def test_sonfin_recall_counts_skip_absent_terms():
    """Per-stream counts equal the schedule's formula; a present term costs 2 LDF, MPYF, ADDF."""
    rng = np.random.default_rng(12)
    net = _network(rng)
    ar = make_arith("float64")
    recall_batch(ar, quantize_network(ar, net), _inputs(rng, net))
    n, m, r, o = N_IN, len(net.mf_centre), N_RULES, N_OUT
    t = int(net.term_mask.sum())
    assert 0 < t < net.term_mask.size
    want = {"LDF": n + 2 * m + r * n + r + 1 + 2 * o * r + 2 * t + o,
            "SUBF": m + r, "MPYF": 2 * m + t + o * r + o,
            "ADDF": r * (n - 1) + (r - 1) + t + o * (r - 1), "STF": m + 2 * r + o,
            "CMPF": (r - 1) + r + (o - 1), "LDFcond": (r - 1) + r + (o - 1),
            "NEGF": r, "EXP": r, "RECIP": 1, "LDIcond": o - 1}
    assert dict(ar.counts) == want


def test_sonfin_recall_scaling_in_tables_equals_host_scaling():
    rng = np.random.default_rng(13)
    net = _network(rng)
    xs = _inputs(rng, net)
    offset, scale = rng.normal(50.0, 10.0, N_IN), rng.uniform(0.5, 2.0, N_IN)
    raw = xs / scale + offset
    ar = make_arith("float64")
    got, _ = recall_batch(ar, quantize_network(ar, net, offset=offset, scale=scale), raw)
    want, _ = recall_batch(ar, quantize_network(ar, net), (raw - offset) * scale)
    np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="both or neither"):
        quantize_network(ar, net, offset=offset)


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
def test_sonfin_recall_asinh_scaling_is_asinh_then_the_network(fmt):
    """Tables with asinh scaling (host.scaling 'baseline') recall exactly as the network does on
    the inputs the format's own asinh gives (the wiring, to the bit), and those inputs are
    numpy's arcsinh within the routine's bound (75 + 2|asinh|) u (tests/test_elementary.py)."""
    rng = np.random.default_rng(14)
    net = _network(rng)
    xs = _inputs(rng, net)
    offset, scale = rng.normal(50.0, 10.0, N_IN), rng.uniform(0.5, 2.0, N_IN)
    raw = np.sinh(xs) / scale + offset
    ar = make_arith(fmt)
    got, _ = recall_batch(ar, quantize_network(ar, net, offset=offset, scale=scale, asinh=True),
                          raw)
    z = [ar.mul(ar.sub(ar.load(ar.encode(raw[:, j])), ar.load(ar.encode(offset[j]))),
                ar.load(ar.encode(scale[j]))) for j in range(N_IN)]
    inputs = np.stack([np.asarray(ar.decode(ar.store(ar.asinh(v))), dtype=float) for v in z], 1)
    want, _ = recall_batch(ar, quantize_network(ar, net), inputs)
    np.testing.assert_array_equal(got, want)
    exact = np.arcsinh(np.stack([np.asarray(ar.to_float(v), dtype=float) for v in z], 1))
    u = 2.0 ** -53 if fmt == "float64" else 2.0 ** -23
    bound = (75 + 2 * np.abs(exact)) * u + (1e-10 if fmt == "float64" else 0.0)  # + interpolant
    assert np.all(np.abs(inputs - exact) <= bound)
    with pytest.raises(ValueError, match="asinh scaling needs"):
        quantize_network(ar, net, asinh=True)


def test_sonfin_recall_far_pattern_caps_without_events_c3x():
    """A pattern far from every rule: the nearest rule fires 1, the others are capped, no UF/V."""
    rng = np.random.default_rng(14)
    net = _network(rng)
    X = np.full((3, N_IN), 40.0) * np.array([[1], [-1], [0.5]])
    f64, c3 = make_arith("float64"), make_arith("c3x")
    ref, fir = recall_batch(f64, quantize_network(f64, net), X)
    got, _ = recall_batch(c3, quantize_network(c3, net), X)
    assert not c3.events and np.all(np.isfinite(got))
    assert np.all(fir.max(axis=1) == 1.0) and np.all(fir.min(axis=1) < 1e-20)
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-4 * np.abs(ref).max())


def test_sonfin_recall_decision_is_first_largest_and_batch_matches_scalar():
    rng = np.random.default_rng(15)
    net = _network(rng)
    X = _inputs(rng, net, 8)
    ar = make_arith("c3x")
    tables = quantize_network(ar, net)
    batch = sonfin_recall(ar, tables, [ar.encode(X[:, j]) for j in range(N_IN)])
    scores = np.stack([ar.decode(w) for w in batch.scores], axis=1)
    assert np.array_equal(batch.decision, scores.argmax(axis=1))
    for b in range(len(X)):
        one = sonfin_recall(ar, tables, [ar.encode(float(v)) for v in X[b]])
        assert [int(w) for w in one.scores] == [int(w[b]) for w in batch.scores]
        assert one.decision == batch.decision[b]


def test_sonfin_recall_rejects_tables_of_another_format():
    rng = np.random.default_rng(16)
    net = _network(rng)
    tables = quantize_network(make_arith("c3x"), net)
    with pytest.raises(ValueError, match="c3x words"):
        sonfin_recall(make_arith("ieee32"), tables, [0.0] * N_IN)
