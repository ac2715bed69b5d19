"""Order tracking (dsp.orders, dsp.cholesky) against an independent joint least-squares fit.

The oracle: numpy.linalg.lstsq (SVD) on the sampled basis [1, cos k phi, sin k phi], k = ½, 1,
2, 3, built here from the TRUE continuous shaft angle -- not from the firmware's harmonic means,
its Gram matrix or its Cholesky solve; the amplitudes sqrt(a_k^2 + b_k^2) and the residual RMS
of that fit.  The signal is what issue 26 measured the old demodulation on: an eddy-current
probe's 1000 um gap (600 um on the other probe), 30.4 revolutions in a 1.2 s window at 200 Hz,
known ½X / 1X / 2X / 3X amplitudes (one order absent on probe 2), 0.1 um noise.  The kernels
see the words the firmware would: y, phi reduced modulo 2 pi, the half angle phi / 2 + pi p.

Acceptance (issue 26): every amplitude within 1 % of the smallest nonzero amplitude (1.5 um) of
the oracle, in float64 and c3x; every format within its derived bound.

Derived bound (first order; u the format's unit roundoff: float64 2**-53, ieee32 2**-24, c3x
2**-23 truncating; fixed point an absolute LSB 2**-f, written below as u times the quantity's
scale 1).  Lanes: each lane word is a running mean of N samples (dsp.window_stats: |error| <=
(N + 1) / 2 * 3 u max|x| for floats, (N + 1) / 2 * 3 LSB for fixed), of values each within
e_x of exact -- the harmonics by sin/cos (3 u, tests/test_elementary.py) and at most
log2(12) + 1 = 5 angle additions (3 u each): e_h = 18 u; a product y' b one more rounding of
|y'| (y' = y - o exact: Sterbenz).  So the harmonic means are within E_h = W + 18 u, W =
(N + 1) / 2 * 3 u, and the y'-lanes within E_y = W Y' + (18 + 1) u Y' (Y' = max |y'|), y'^2
within W Y'^2 + u Y'^2.  Gram (eq. 4 of dsp.orders): an entry is 1/2 (C +- C) - m m: |dG| <=
3 E_h + 4 u, and the Cholesky backward error (D + 1) u of |L||L^T| <= D (Higham Thm 10.3, 10.4;
|L_ij| <= 1) plus rsqrt's 6 u per pivot: eps_G = 3 E_h + (4 + D (D + 1) + 6) u.  Right-hand
side: |dr~| <= E_y + |mean y'| E_h + 2 u Y'.  Then ||dx||_2 <= ||G~^-1||_2 (sqrt(D) max|dr~| + D
eps_G ||x||_2) (a perturbed SPD system, Higham §7.1), ||G~^-1||_2 = 1 / lambda_min of the
oracle's centred Gram, and |dA_k| <= ||dx_k|| + 4 u A_k (squares, sum, sqrt).  The residual
power F = r~^T G~^-1 r~ moves by 2 ||x|| ||dr~|| + ||x||^2 ||dG~|| and var(y') by the y'^2
lane's error + 2 |mean y'| E_y: |d mean(e^2)| <= that sum + (D + 3) u var; |d nonsync| <= |d
power| / nonsync (nonsync^2 = power; first order, half of it, doubled for the sqrt's 8 u).
"""

import math
from collections import Counter

import numpy as np
import pytest

from dsp import cholesky
from dsp.formats import make_arith
from dsp.orders import (
    AMPLITUDE_NAMES,
    ORDERS,
    ORDERS_3X,
    ORDERS_SIGNAL,
    amplitude_names,
    harmonics,
    lane_names,
    order_fit,
    order_lanes,
    order_offsets,
)
from dsp.window_stats import mean_update, window_inverse

FS, N = 200.0, 240                       # 1.2 s
REVS = 30.4                              # revolutions per window
NOISE = 0.1
TRUE = {1: (1000.0, {0.5: (2.0, 0.2), 1: (10.0, 1.1), 2: (5.0, -0.7), 3: (3.0, 2.0)}),
        2: (600.0, {0.5: (1.5, 0.0), 1: (0.0, 0.0), 2: (5.0, 0.4), 3: (2.5, -1.0)})}
SMALLEST = 1.5
FORMATS = {"float64": 2.0 ** -53, "c3x": 2.0 ** -23, "ieee32": 2.0 ** -24, "q12.20": 2.0 ** -20}
"""u per format; q12.20 holds a 1000 um gap and y'^2 of the vibration (< 2048) without
saturating."""


def _signal(seed: int = 1, orders=ORDERS_SIGNAL, probes=TRUE):
    """True angle (continuous), the keyphasor's words phi, half, and y1, y2."""
    ang = 2 * math.pi * REVS / (N / FS) * np.arange(N) / FS + 0.3
    rng = np.random.default_rng(seed)
    ys = [dc + sum(a * np.cos(k * ang - p) for k, (a, p) in parts.items() if k in orders)
          + rng.normal(0.0, NOISE, N) for dc, parts in probes.values()]
    return ang, np.mod(ang, 2 * math.pi), np.mod(ang / 2, 2 * math.pi), ys


def _basis(ang, orders=ORDERS_SIGNAL):
    return np.column_stack([np.ones_like(ang)] + [f(k * ang) for k in orders
                                                  for f in (np.cos, np.sin)])


def _oracle(ang, y, orders=ORDERS_SIGNAL):
    """numpy lstsq on [1, cos k phi, sin k phi]: amplitudes (K,), coefficients (2K,), residual
    RMS."""
    x = np.linalg.lstsq(_basis(ang, orders), y, rcond=None)[0]
    e = y - _basis(ang, orders) @ x
    return np.hypot(x[1::2], x[2::2]), x[1:], math.sqrt(np.mean(e ** 2))


def _run(fmt, ang, phi, half, ys, orders=ORDERS_SIGNAL, fit=order_fit):
    """The firmware's kernels over one window: offsets, lanes, running means, the fit."""
    ar = make_arith(fmt)
    residual = orders == ORDERS_SIGNAL
    means = [ar.encode(0.0)] * len(lane_names(orders, residual=residual))
    offsets = [ar.encode(0.0)] * 2
    for n in range(N):
        w1, w2 = ar.encode(ys[0][n]), ar.encode(ys[1][n])
        offsets = order_offsets(offsets, w1, w2, n == 0, ar=ar)
        words = order_lanes(w1, w2, offsets, ar.encode(phi[n]), ar=ar, orders=orders,
                            residual=residual,
                            half=ar.encode(half[n]) if 0.5 in orders else None)
        inv = window_inverse(n + 1, ar=ar)
        means = [mean_update(m, w, inv, ar=ar) for m, w in zip(means, words)]
    amps, powers = fit(means, ar=ar, orders=orders, residual=residual)
    amps = np.array([float(ar.decode(a)) for a in amps]).reshape(len(orders), 2).T
    return amps, [float(ar.decode(p)) for p in powers], ar


def _bounds(fmt, ang, ys):
    """Per probe (amplitude bound, power bound) of the module docstring."""
    u = FORMATS[fmt]
    d = 2 * len(ORDERS_SIGNAL)
    b = _basis(ang)[:, 1:]
    gram = np.cov(b.T, bias=True)                             # the centred Gram (4)
    inv_norm = 1.0 / np.linalg.eigvalsh(gram).min()
    w = (N + 1) / 2 * 3 * u
    e_h = w + 18 * u
    eps_g = 3 * e_h + (4 + d * (d + 1) + 6) * u
    out = []
    for y in ys:
        yd = y - y[0]
        big = np.abs(yd).max()
        e_y = w * big + 19 * u * big
        e_sq = w * big ** 2 + u * big ** 2
        dr = e_y + abs(yd.mean()) * e_h + 2 * u * big
        amps, x, _ = _oracle(ang, y)
        xn = np.linalg.norm(x)
        dx = inv_norm * (math.sqrt(d) * dr + d * eps_g * xn)
        power = e_sq + 2 * abs(yd.mean()) * e_y + 2 * xn * math.sqrt(d) * dr + \
            xn ** 2 * d * eps_g + (d + 3) * u * yd.var()
        out.append((dx + 4 * u * amps, power))
    return out


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_amplitudes_and_nonsync_match_joint_least_squares(fmt):
    """The issue-26 acceptance: 1000 um gap, 30.4 turns per window, ½X..3X known."""
    ang, phi, half, ys = _signal()
    amps, powers, ar = _run(fmt, ang, phi, half, ys)
    assert not ar.events, ar.events                     # no saturation, no overflow
    for i, (y, (bound, pbound)) in enumerate(zip(ys, _bounds(fmt, ang, ys))):
        want, _, rms = _oracle(ang, y)
        err = np.abs(amps[i] - want)
        nonsync = math.sqrt(max(powers[i], 0.0))
        print(f"LEAKAGE {fmt:7s} probe {i + 1}: worst amplitude error {err.max():.3g} um = "
              f"{err.max() / SMALLEST:.2g} of the smallest; bound {bound.max():.3g}; nonsync "
              f"{nonsync:.6f} vs {rms:.6f} (power error {abs(powers[i] - rms ** 2):.2g}, "
              f"bound {pbound:.2g})")
        assert np.all(err <= bound), (err, bound)
        assert abs(powers[i] - rms ** 2) <= pbound
        if fmt in ("float64", "c3x"):
            assert err.max() <= 0.01 * SMALLEST, err
        # the oracle itself is right: the amplitudes written into the signal, within noise
        true = np.array([TRUE[i + 1][1][k][0] for k in ORDERS_SIGNAL])
        assert np.all(np.abs(want - true) < 0.05) and abs(rms - NOISE) < 0.02


def test_whole_revolutions_without_a_gap_are_the_old_demodulation():
    """Over whole revolutions without a DC the basis is orthogonal: the fit's amplitudes are
    2 |mean(y e^-jk phi)| (the demodulation the fit replaced), to rounding."""
    n_turns = 25                                       # 200 samples, 8 per turn
    ang = 2 * math.pi * np.arange(N) / 8
    y = 7 * np.cos(ang - 0.4) + 3 * np.cos(2 * ang + 1.0)
    ys = [y, 0.5 * y]
    amps, _, _ = _run("float64", ang[:N], np.mod(ang, 2 * math.pi), None, ys, orders=ORDERS)
    demod = [2 * abs(np.mean(y[:8 * n_turns] * np.exp(-1j * k * ang[:8 * n_turns])))
             for k in ORDERS]
    np.testing.assert_allclose(amps[0], demod, atol=1e-12)
    np.testing.assert_allclose(amps[1], 0.5 * np.array(demod), atol=1e-12)


@pytest.mark.parametrize("orders", [ORDERS, ORDERS_3X])
def test_integer_order_sets_match_their_oracle(orders):
    """1X / 2X (the ``orders`` tables) and 1X-3X, with the gap, over 30.4 turns."""
    ang, phi, _, ys = _signal(orders=orders)
    amps, powers, _ = _run("c3x", ang, phi, None, ys, orders=orders)
    assert powers == []
    for i, y in enumerate(ys):
        want = _oracle(ang, y, orders)[0]
        assert np.abs(amps[i] - want).max() <= 0.01 * SMALLEST


def test_an_order_without_excitation_of_its_own_is_dropped_not_amplified():
    """No valid angle (phi = 0 throughout): every basis function is constant, every pivot
    under the floor; the amplitudes are ~0 and the residual is the whole variance."""
    _, _, _, ys = _signal()
    zero = np.zeros(N)
    for fmt in ("float64", "c3x"):
        amps, powers, ar = _run(fmt, zero, zero, zero, ys)
        assert np.all(amps < 1e-12)
        for y, p in zip(ys, powers):
            assert p == pytest.approx(np.var(y), rel=1e-4)


def test_the_fit_needs_the_dc_correction_and_the_gram_matrix():
    """What the fit corrects: the old demodulation, 2 |mean(y e^-jk phi)| over the same
    window, misses the 1 % acceptance by far (issue 26 measured 11.5-30.2 um for 10)."""
    ang, phi, half, ys = _signal()
    for i, y in enumerate(ys):
        want = _oracle(ang, y)[0]
        old = np.array([2 * abs(np.mean(y * np.exp(-1j * k * ang))) for k in ORDERS_SIGNAL])
        assert np.abs(old - want).max() > 0.5


def test_names_follow_the_kernels_order():
    assert AMPLITUDE_NAMES == ("amp(y1,1X)", "amp(y2,1X)", "amp(y1,2X)", "amp(y2,2X)")
    assert amplitude_names(ORDERS_SIGNAL)[:2] == ("amp(y1,0.5X)", "amp(y2,0.5X)")
    assert harmonics(ORDERS) == (1, 2, 3, 4)
    assert harmonics(ORDERS_SIGNAL) == (1, 2, 3, 4, 5, 6, 7, 8, 10, 12)
    names = lane_names(ORDERS, residual=False)
    assert names[:8] == ("cos1", "sin1", "cos2", "sin2", "cos3", "sin3", "cos4", "sin4")
    assert names[8:] == ("y1", "y1c1", "y1s1", "y1c2", "y1s2", "y2", "y2c1", "y2s1", "y2c2",
                         "y2s2")
    sig = lane_names(ORDERS_SIGNAL, residual=True)
    assert sig[:4] == ("cos0.5", "sin0.5", "cos1", "sin1") and "y1sq" in sig
    assert len(sig) == 2 * 10 + 2 * (2 + 8)


def test_instruction_mix_is_the_documented_schedule():
    """order_lanes (½X-3X with the residual): per dsp.orders' docstring, besides the half
    angle's sin and cos: 8 angle additions (4 MPYF, ADDF, SUBF), per probe the offset (ADDF,
    LDFcond, STF), y' (SUBF), y'^2 and 8 products (MPYF), every lane word stored."""
    ar = make_arith("c3x")
    w = ar.encode(1.25)
    ar.reset_counts()
    h = ar.load(w)
    ar.cos(h)
    ar.sin(h)
    routines = Counter(ar.counts)
    ar.reset_counts()
    offsets = order_offsets([w, w], w, w, True, ar=ar)
    order_lanes(w, w, offsets, w, ar=ar, orders=ORDERS_SIGNAL, residual=True, half=w,
                sc=(ar.const(0.5), ar.const(0.5)))
    own = Counter(ar.counts) - routines
    for m, n in {"MPYF": 8 * 4 + 2 * 9, "ADDF": 8 + 2, "SUBF": 8 + 2, "LDFcond": 2,
                 "STF": 2 + 2 * 10 + 2 * 10}.items():
        assert own[m] == n, (m, own[m], n)


def test_cholesky_solves_an_spd_system_and_drops_a_dependent_column():
    """dsp.cholesky against numpy: G x = b for an SPD G; with a column equal to an earlier
    one the pivot falls under the floor and that coefficient is 0 (the least-squares solution
    without it)."""
    rng = np.random.default_rng(4)
    a = rng.normal(size=(40, 5))
    g, b = a.T @ a / 40, rng.normal(size=5)
    ar = make_arith("float64")
    low, inv = cholesky.cholesky(lambda i, j: g[i, j], 5, ar=ar, floor=2.0 ** -10)
    x = cholesky.backward(low, inv, cholesky.forward(low, inv, list(b), ar=ar), ar=ar)
    np.testing.assert_allclose(x, np.linalg.solve(g, b), rtol=1e-10)
    a[:, 3] = a[:, 1]
    g = a.T @ a / 40
    low, inv = cholesky.cholesky(lambda i, j: g[i, j], 5, ar=ar, floor=2.0 ** -10)
    x = cholesky.backward(low, inv, cholesky.forward(low, inv, list(g @ np.ones(5)), ar=ar),
                          ar=ar)
    keep = [0, 1, 2, 4]
    want = np.linalg.solve(g[np.ix_(keep, keep)], (g @ np.ones(5))[keep])
    assert x[3] == 0.0
    np.testing.assert_allclose(np.array(x)[keep], want, rtol=1e-9)


def test_other_order_sets_refused():
    with pytest.raises(ValueError, match="orders must be"):
        order_lanes(0.0, 0.0, [0.0, 0.0], 0.0, ar=make_arith("float64"), orders=(1,))
    with pytest.raises(ValueError, match="half angle"):
        order_lanes(0.0, 0.0, [0.0, 0.0], 0.0, ar=make_arith("float64"), orders=ORDERS_SIGNAL)
    with pytest.raises(ValueError, match="lane means"):
        order_fit([0.0] * 6, ar=make_arith("float64"))
