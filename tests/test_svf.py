"""SVF kernel (dsp.svf, eq. 12): float64 vs scipy.signal, derivatives vs analytic, bad input."""

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from dsp import svf
from dsp.formats import make_arith


def _scipy_derivatives(x, *, order, cutoff, fs, method):
    """y_F^(j), j < order, by scipy alone: butter -> tf s^j F(s) -> cont2discrete -> dlsim."""
    b, a = ss.butter(order, cutoff, analog=True)
    out = []
    for j in range(order):
        num = np.zeros(j + 1)
        num[0] = b[-1]                                   # b[-1] * s^j
        sysd = ss.cont2discrete((num, a), 1.0 / fs, method=method)
        out.append(ss.dlsim(sysd, x)[1][:, 0])
    return np.stack(out, axis=1)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_svf_zoh_float64_matches_scipy_within_1e12_relative():
    rng = np.random.default_rng(11)
    x = rng.standard_normal(400)
    design = svf.svf_design(order=4, cutoff=2 * np.pi * 200, fs=2000.0)
    got = svf.svf_run(x, svf.svf_coeffs(design, ar=make_arith("float64")),
                      ar=make_arith("float64")) * design.deriv_scale
    want = _scipy_derivatives(x, order=4, cutoff=design.cutoff, fs=2000.0, method="zoh")
    rel = np.max(np.abs(got - want), axis=0) / np.max(np.abs(want), axis=0)
    print("zoh max relative error per derivative:", rel)
    assert np.all(rel < 1e-12)


@pytest.mark.parametrize("method", ["bilinear", "foh"])
@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_svf_bilinear_foh_float64_match_scipy_in_normalised_time(order, method):
    """Normalised time (cutoff 1 rad/s) keeps scipy's tf path well conditioned (rcond ~ 1)."""
    rng = np.random.default_rng(order)
    x = rng.standard_normal(300)
    fs = 200.0 / (2 * np.pi * 30)                        # 200 Hz sampling, 30 Hz cutoff
    design = svf.svf_design(order=order, cutoff=1.0, fs=fs, method=method)
    ar = make_arith("float64")
    got = svf.svf_run(x, svf.svf_coeffs(design, ar=ar), ar=ar)
    want = _scipy_derivatives(x, order=order, cutoff=1.0, fs=fs, method=method)
    rel = np.max(np.abs(got - want), axis=0) / np.max(np.abs(want), axis=0)
    assert np.all(rel < 1e-12), rel


def test_svf_kernel_batch_equals_reference_per_stream():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((200, 5))
    design = svf.svf_design(order=4, cutoff=2 * np.pi * 30, fs=200.0)
    ar = make_arith("float64")
    got = svf.svf_run(x, svf.svf_coeffs(design, ar=ar), ar=ar)
    for s in range(5):
        np.testing.assert_allclose(got[:, :, s], svf.svf_reference(x[:, s], design),
                                   rtol=0, atol=1e-13)


def test_svf_step_counts_match_documented_schedule():
    design = svf.svf_design(order=4, fs=2000.0)
    ar = make_arith("float64")
    co = svf.svf_coeffs(design, ar=ar)
    state = svf.svf_init(co, ar=ar)
    svf.svf_step(state, ar.const(1.0), co, ar=ar)
    n = 4
    assert ar.counts["MPYF"] == n * (n + 1) and ar.counts["ADDF"] == n * n
    assert ar.counts["LDF"] == 1 + n * (2 * n + 1) and ar.counts["STF"] == n


def test_svf_derivatives_of_slow_sinusoid_within_zoh_gain_phase_error():
    """y_F^(j) of sin(w t) at sample instants vs (jw)^j F(jw) e^{-jwT/2} (ZOH half-sample delay).

    The rest is the hold: its sinc gain, (wT)^2/24, and the sample-synchronous images at
    fs -/+ f, of relative size f T |F(j(ws - w))| ((ws - w)/w)^j each (two images).
    """
    fs, f = 2000.0, 5.0
    design = svf.svf_design(order=4, fs=fs)
    ar = make_arith("float64")
    t = np.arange(3000) / fs
    w, ws, T = 2 * np.pi * f, 2 * np.pi * fs, 1.0 / fs
    got = svf.svf_run(np.sin(w * t), svf.svf_coeffs(design, ar=ar), ar=ar) * design.deriv_scale
    b, a = ss.butter(4, design.cutoff, analog=True)
    resp = lambda om: np.polyval(b, 1j * om) / np.polyval(a, 1j * om)   # noqa: E731
    steady = slice(1500, None)
    for j in range(3):
        want = np.imag((1j * w) ** j * resp(w) * np.exp(-0.5j * w * T) * np.exp(1j * w * t))
        err = np.max(np.abs(got[steady, j] - want[steady])) / w ** j
        bound = (w * T) ** 2 / 24 + 2 * f * T * abs(resp(ws - w)) * ((ws - w) / w) ** j
        print(f"derivative {j}: error {err:.3g}, bound {bound:.3g}")
        assert err <= bound


@pytest.mark.parametrize("kwargs, name", [
    ({"cutoff": 0.0}, "cutoff"), ({"cutoff": -1.0}, "cutoff"), ({"cutoff": np.nan}, "cutoff"),
    ({"order": 0}, "order"), ({"order": 2.5}, "order"), ({"fs": 0.0}, "fs"),
    ({"method": "euler"}, "method"),
])
def test_svf_design_bad_parameter_raises_valueerror_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name):
        svf.svf_design(**kwargs)


def test_svf_non_finite_or_misshaped_input_raises_valueerror():
    ar = make_arith("float64")
    co = svf.svf_coeffs(svf.svf_design(), ar=ar)
    with pytest.raises(ValueError, match="x"):
        svf.svf_run(np.array([0.0, np.inf]), co, ar=ar)
    with pytest.raises(ValueError, match="state"):
        svf.svf_step([0.0, 0.0], ar.const(1.0), co, ar=ar)
    with pytest.raises(ValueError, match="state"):
        svf.svf_step([0.0, np.nan, 0.0, 0.0], ar.const(1.0), co, ar=ar)


@settings(max_examples=25, deadline=None)
@given(order=st.integers(1, 6), ratio=st.floats(0.02, 2.0),
       method=st.sampled_from(["zoh", "foh", "bilinear"]), seed=st.integers(0, 2**32 - 1))
def test_svf_kernel_equals_dlsim_reference_for_any_design(order, ratio, method, seed):
    """Property: for any order, cutoff/fs ratio and method the kernel is the state recursion."""
    design = svf.svf_design(order=order, cutoff=2 * np.pi * 200.0 * ratio, fs=200.0,
                            method=method)
    x = np.random.default_rng(seed).standard_normal(40)
    ar = make_arith("float64")
    got = svf.svf_run(x, svf.svf_coeffs(design, ar=ar), ar=ar)
    want = svf.svf_reference(x, design)
    assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
