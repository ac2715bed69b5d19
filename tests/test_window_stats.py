"""Windowed statistics (dsp.window_stats): Welford vs numpy, no cancellation, bad input."""

import numpy as np
import pytest

from dsp import window_stats as ws
from dsp.formats import make_arith


def test_window_float64_matches_numpy_block_mean_std():
    rng = np.random.default_rng(2)
    x = rng.standard_normal((128 * 3 + 7, 4)) * [1.0, 10.0, 0.1, 3.0]
    m, s = ws.window_run(x, n_window=128, ar=make_arith("float64"))
    mr, sr = ws.window_reference(x, n_window=128)
    assert m.shape == (3, 4)
    np.testing.assert_allclose(m, mr, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s, sr, rtol=1e-13)


@pytest.mark.parametrize("fmt, u", [("ieee32", 2.0 ** -24), ("c3x", 2.0 ** -23)])
def test_window_large_offset_does_not_cancel(fmt, u):
    """mean 1e4, sigma 1: sum(x^2) - N mean^2 in single precision would lose everything
    (1e8 * 2**-23 >> 1); Welford keeps the error at ~ N u |mean| / sigma (Chan, Golub & LeVeque
    1983) and that bound is asserted."""
    rng = np.random.default_rng(4)
    x = 1e4 + rng.standard_normal(128)
    m, s = ws.window_run(x, n_window=128, ar=make_arith(fmt))
    mr, sr = ws.window_reference(x, n_window=128)
    rel_std = abs(s[0] / sr[0] - 1)
    print(f"{fmt}: mean error {abs(m[0] - mr[0]):.2e}, std relative error {rel_std:.2e}")
    assert rel_std <= 4 * 128 * u * 1e4 / sr[0]
    assert abs(m[0] - mr[0]) <= 3 * (128 + 1) / 2 * u * np.max(np.abs(x))


def test_window_state_is_o1_and_restarts_after_finish():
    ar = make_arith("float64")
    st = ws.window_init(n_window=4, ar=ar)
    for v in (1.0, 2.0, 3.0, 4.0):
        ws.window_step(st, ar.encode(v), ar=ar)
    m, s = ws.window_finish(st, ar=ar)
    assert ar.decode(m) == 2.5 and np.isclose(ar.decode(s), np.sqrt(5.0 / 3.0), rtol=1e-15)
    assert st.n == 0 and ar.decode(st.mean) == 0.0
    assert set(vars(st)) == {"n_window", "n", "mean", "s"}


def test_window_bad_input_raises_valueerror():
    ar = make_arith("float64")
    with pytest.raises(ValueError, match="n_window"):
        ws.window_init(n_window=1, ar=ar)
    st = ws.window_init(n_window=2, ar=ar)
    with pytest.raises(ValueError, match="x"):
        ws.window_step(st, np.nan, ar=ar)
    with pytest.raises(ValueError, match="window holds"):
        ws.window_finish(st, ar=ar)
    with pytest.raises(ValueError, match="x"):
        ws.window_run(np.array([1.0, np.inf]), n_window=2, ar=ar)
