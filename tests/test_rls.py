"""RLS kernel (dsp.rls, eqs. 6-11): float64 vs least squares, padasip, safeguards, bad input.

With P(0) = p0 I and theta(0) = 0, RLS after K samples solves exactly (in exact arithmetic)
    min  sum_k lam^(K-k) (y_k - psi_k^T theta)^2 + lam^K |theta|^2 / p0,
so the comparison below includes the prior rows and is an identity, not an approximation; the
plain lstsq comparison differs from it by O(1 / (p0 sigma_min)) ~ 1e-11 here.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dsp import rls
from dsp.formats import make_arith

THETA = np.array([1.0, -2.0, 0.5, 3.0])


def _data(k=400, d=4, seed=5, noise=0.01):
    rng = np.random.default_rng(seed)
    psi = rng.standard_normal((k, d))
    return psi, psi @ THETA[:d] + noise * rng.standard_normal(k)


def _weighted_lstsq(psi, y, lam, p0):
    k, d = psi.shape
    w = np.sqrt(lam ** (k - 1 - np.arange(k)))
    a = np.vstack([psi * w[:, None], np.sqrt(lam ** k / p0) * np.eye(d)])
    return np.linalg.lstsq(a, np.concatenate([y * w, np.zeros(d)]), rcond=None)[0]


def test_rls_lam1_large_p0_matches_lstsq_within_1e8():
    psi, y = _data()
    _, hist = rls.rls_run(psi, y, lam=1.0, p0=1e8, ar=make_arith("float64"))
    ls = np.linalg.lstsq(psi, y, rcond=None)[0]
    rel = np.max(np.abs(hist[-1] - ls)) / np.max(np.abs(ls))
    print(f"lam=1 vs lstsq: {rel:.2e}")
    assert rel < 1e-8


@pytest.mark.parametrize("lam", [1.0, 0.99, 0.95])
def test_rls_matches_exponentially_weighted_lstsq_within_1e8(lam):
    psi, y = _data()
    _, hist = rls.rls_run(psi, y, lam=lam, p0=1e4, ar=make_arith("float64"))
    want = _weighted_lstsq(psi, y, lam, 1e4)
    rel = np.max(np.abs(hist[-1] - want)) / np.max(np.abs(want))
    print(f"lam={lam} vs weighted lstsq: {rel:.2e}")
    assert rel < 1e-8


def test_rls_kernel_equals_textbook_reference_and_padasip():
    psi, y = _data(k=300)
    _, hist = rls.rls_run(psi, y, lam=0.98, p0=100.0, ar=make_arith("float64"))
    ref = rls.rls_reference(psi, y, lam=0.98, p0=100.0)
    np.testing.assert_allclose(hist, ref, rtol=1e-10, atol=1e-12)
    import padasip as pa  # in the test extra: an independent RLS implementation
    f = pa.filters.FilterRLS(4, mu=0.98, eps=1 / 100.0, w="zeros")
    for k in range(len(y)):
        f.adapt(y[k], psi[k])
    np.testing.assert_allclose(hist[-1], f.w, rtol=1e-8)


def test_rls_batch_of_streams_equals_each_stream():
    psi, y = _data(k=150)
    psi_b = np.stack([psi, -psi, 2 * psi], axis=-1)
    y_b = np.stack([y, y, y], axis=-1)
    _, hist = rls.rls_run(psi_b, y_b, lam=1.0, p0=1e3, ar=make_arith("float64"))
    for s in range(3):
        _, one = rls.rls_run(psi_b[..., s], y, lam=1.0, p0=1e3, ar=make_arith("float64"))
        np.testing.assert_array_equal(hist[..., s], one)


def test_rls_p_is_symmetric_positive_definite():
    psi, y = _data(k=200)
    ar = make_arith("float64")
    state, _ = rls.rls_run(psi, y, lam=0.97, p0=1e3, ar=ar)
    p = rls.p_matrix(state, ar=ar)
    np.testing.assert_array_equal(p, p.T)
    assert np.all(np.linalg.eigvalsh(p) > 0)


def test_rls_step_counts_match_documented_schedule():
    d, tri = 4, 10
    for lam, extra in [(1.0, 0), (0.99, tri)]:
        ar = make_arith("float64")
        st = rls.rls_init(d, p0=10.0, ar=ar)
        rls.rls_step(st, [ar.encode(1.0)] * d, ar.encode(1.0), lam=lam, ar=ar)
        assert ar.counts["MPYF"] == d * d + 4 * d + tri + extra
        assert ar.counts["STF"] == d + d + tri + 1          # h spill, theta, P, eps
        assert ar.counts["RECIP"] == 1


def test_rls_nonpositive_denominator_is_counted_and_theta_kept():
    ar = make_arith("float64")
    st = rls.rls_init(2, p0=10.0, ar=ar, theta0=[1.0, 2.0])
    st.p = [ar.encode(-5.0), ar.encode(0.0), ar.encode(-5.0)]          # P lost definiteness
    st, _ = rls.rls_step(st, [ar.encode(1.0), ar.encode(1.0)], ar.encode(0.0), lam=1.0, ar=ar)
    assert int(st.bad_denominators) == 1 and bool(st.diverged)
    assert [ar.decode(w) for w in st.theta] == [1.0, 2.0]
    np.testing.assert_array_equal(rls.p_matrix(st, ar=ar), 10.0 * np.eye(2))


def test_rls_covariance_windup_resets_are_counted():
    """lam = 0.5 with no excitation: trace(P) doubles each step until trace_max resets it."""
    ar = make_arith("float64")
    st = rls.rls_init(2, p0=1.0, ar=ar)
    zero = ar.encode(0.0)
    for _ in range(10):
        st, _ = rls.rls_step(st, [zero, zero], zero, lam=0.5, ar=ar, trace_max=20.0)
    assert int(st.resets) == 2 and bool(st.diverged)     # trace 32 at steps 4 and 8
    assert np.trace(rls.p_matrix(st, ar=ar)) == 8.0


@pytest.mark.parametrize("lam", [0.0, -0.5, 1.5, np.nan])
def test_rls_lam_outside_unit_interval_raises_valueerror(lam):
    ar = make_arith("float64")
    st = rls.rls_init(2, p0=1.0, ar=ar)
    with pytest.raises(ValueError, match="lam"):
        rls.rls_step(st, [ar.encode(1.0)] * 2, ar.encode(1.0), lam=lam, ar=ar)


def test_rls_bad_shapes_and_values_raise_valueerror_naming_them():
    ar = make_arith("float64")
    st = rls.rls_init(3, p0=1.0, ar=ar)
    with pytest.raises(ValueError, match="psi"):
        rls.rls_step(st, [ar.encode(1.0)] * 2, ar.encode(1.0), lam=1.0, ar=ar)
    with pytest.raises(ValueError, match="y"):
        rls.rls_step(st, [ar.encode(1.0)] * 3, np.nan, lam=1.0, ar=ar)
    with pytest.raises(ValueError, match="p0"):
        rls.rls_init(3, p0=0.0, ar=ar)
    with pytest.raises(ValueError, match="psi"):
        rls.rls_run(np.ones((5, 3)), np.ones(4), lam=1.0, p0=1.0, ar=ar)


@pytest.mark.parametrize("form", rls.FORMS)
@settings(max_examples=20, deadline=None)
@given(d=st.integers(1, 6), lam=st.floats(0.9, 1.0), p0=st.floats(1.0, 1e4),
       seed=st.integers(0, 2**32 - 1))
def test_rls_kernel_equals_textbook_reference_for_any_setting(form, d, lam, p0, seed):
    """Property: the packed symmetric update and the UD kernel == full-matrix textbook RLS
    (float64)."""
    rng = np.random.default_rng(seed)
    psi = rng.standard_normal((30, d))
    y = psi @ rng.standard_normal(d) + 0.1 * rng.standard_normal(30)
    _, hist = rls.rls_run(psi, y, lam=lam, p0=p0, ar=make_arith("float64"), form=form)
    ref = rls.rls_reference(psi, y, lam=lam, p0=p0)
    np.testing.assert_allclose(hist, ref, rtol=1e-8, atol=1e-9 * np.max(np.abs(ref)))


# ---- the UD (Bierman) form ---------------------------------------------------------------------
# In exact arithmetic Bierman's UD update is the same recursion as eqs. 8-11 (P = U D U^T), so in
# float64 the two forms differ only by rounding: per sample a relative perturbation of O(d u) of
# a problem with kappa_2(R) ~ 10 here, accumulated over K samples forgotten at rate 1 - lam:
# <= K (4d + 10) u kappa ~ 300 * 34 * 1.1e-16 * 10 ~ 1e-11 worst case; measured ~1e-15.  1e-12.

@pytest.mark.parametrize("d", [1, 2, 4, 6])
@pytest.mark.parametrize("lam", [1.0, 0.99, 0.95])
def test_ud_equals_conventional_in_float64_within_1e12(d, lam):
    rng = np.random.default_rng(d)
    psi = rng.standard_normal((300, d))
    y = psi @ rng.standard_normal(d) + 0.01 * rng.standard_normal(300)
    ar = make_arith("float64")
    _, ud = rls.rls_run(psi, y, lam=lam, p0=100.0, ar=ar, form="ud")
    _, conv = rls.rls_run(psi, y, lam=lam, p0=100.0, ar=ar)
    rel = np.max(np.abs(ud - conv)) / np.max(np.abs(conv))
    print(f"ud vs conventional d={d} lam={lam}: {rel:.2e}")
    assert rel < 1e-12


def test_ud_p_matrix_is_u_d_ut_and_equals_conventional_p():
    psi, y = _data(k=200)
    ar = make_arith("float64")
    ud, _ = rls.rls_run(psi, y, lam=0.97, p0=1e3, ar=ar, form="ud")
    conv, _ = rls.rls_run(psi, y, lam=0.97, p0=1e3, ar=ar)
    u, dd = rls.ud_factors(ud, ar=ar)
    assert np.array_equal(np.diag(u), np.ones(4)) and np.array_equal(np.tril(u, -1), 0 * u)
    assert np.all(dd > 0)
    np.testing.assert_allclose(rls.p_matrix(ud, ar=ar), rls.p_matrix(conv, ar=ar), rtol=1e-12)
    with pytest.raises(ValueError, match="ud"):
        rls.ud_factors(conv, ar=ar)


@pytest.mark.parametrize("d", [4, 6])
def test_ud_step_counts_match_documented_schedule(d):
    """MPYF: eps d, f d(d-1)/2, g and alpha 2d, D_j 1 + (d-1)(2 + [lam<1]), mu d-1, U and k
    d(d-1), theta 2d; STF: eps, f d-1, D d, k d + d(d-1)/2, U d(d-1)/2, theta d; d RECIP."""
    tri = d * (d - 1) // 2
    for lam, extra in [(1.0, 0), (0.99, d - 1)]:
        ar = make_arith("float64")
        st = rls.rls_init(d, p0=10.0, ar=ar, form="ud")
        rls.rls_step(st, [ar.encode(1.0)] * d, ar.encode(1.0), lam=lam, ar=ar)
        assert ar.counts["MPYF"] == d + tri + 2 * d + 1 + 2 * (d - 1) + extra + (d - 1) \
            + 2 * tri + 2 * d
        assert ar.counts["STF"] == d * d + 3 * d
        assert ar.counts["RECIP"] == d and ar.counts["NEGF"] == d - 1
        assert "CMPF" not in ar.counts        # alpha >= lam > 0 by construction: no check


def test_ud_covariance_windup_resets_are_counted():
    """As for the conventional form: lam = 0.5, no excitation, trace(P) = 2 * 2^k > 20 resets."""
    ar = make_arith("float64")
    st = rls.rls_init(2, p0=1.0, ar=ar, form="ud")
    zero = ar.encode(0.0)
    for _ in range(10):
        st, _ = rls.rls_step(st, [zero, zero], zero, lam=0.5, ar=ar, trace_max=20.0)
    assert int(st.resets) == 2 and int(st.bad_denominators) == 0
    assert np.trace(rls.p_matrix(st, ar=ar)) == 8.0


def test_unknown_form_raises_valueerror():
    with pytest.raises(ValueError, match="form"):
        rls.rls_init(2, p0=1.0, ar=make_arith("float64"), form="qr")
