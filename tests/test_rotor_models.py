"""Rotor models (dsp.rotor_models, dsp.chain): recovery maps and identification on a run-up.

The data come from the Jeffcott equations (24)-(25) integrated here, independently of the
kernels: the linear ODE y'' + 2 xi w0 y' + w0^2 y = F_i(t) is discretized exactly for a
piecewise-linear input (first-order hold, scipy.signal.cont2discrete 'foh') at 40 kHz and
filtered with scipy.signal.lfilter, then sampled at fs.  At 40 kHz the hold's interpolation
error on the 1X force is < (w T)^2 / 8 = 1e-5 relative.  Units: mm (e = 0.125 mm).

Identification targets are the issue's; docs/design.md "SVF and sample rate" holds the batch
least-squares prototype's numbers they were set from.
"""

import numpy as np
import pytest
import scipy.signal as ss

from dsp import chain
from dsp import rotor_models as rm
from dsp.formats import make_arith

W0, XI, E, PHI0 = 2 * np.pi * 35, 0.02, 0.125, 0.6


def jeffcott_runup(*, fs, seconds=40.0, f_start=10.0, f_end=60.0, noise=0.5e-3, fs_int=40000.0,
                   rng=None):
    """Run-up record {y1, y2 (mm), phi (mod 2 pi), dphi, ddphi} sampled at ``fs``."""
    rng = np.random.default_rng(0) if rng is None else rng
    t = np.arange(int(round(seconds * fs_int)) + 1) / fs_int
    rate = 2 * np.pi * (f_end - f_start) / seconds
    w = 2 * np.pi * f_start + rate * t
    phi = 2 * np.pi * f_start * t + 0.5 * rate * t ** 2
    ph = phi + PHI0
    f1 = E * (rate * np.sin(ph) + w ** 2 * np.cos(ph))              # eq. (24)
    f2 = E * (-rate * np.cos(ph) + w ** 2 * np.sin(ph))             # eq. (25)
    num, den, _ = ss.cont2discrete(([1.0], [1.0, 2 * XI * W0, W0 ** 2]), 1 / fs_int,
                                   method="foh")
    b, a = np.ravel(num), np.ravel(den)
    sl = slice(0, None, int(round(fs_int / fs)))
    n = len(t[sl])
    return {"y1": ss.lfilter(b, a, f1)[sl] + noise * rng.standard_normal(n),
            "y2": ss.lfilter(b, a, f2)[sl] + noise * rng.standard_normal(n),
            "phi": np.mod(phi[sl], 2 * np.pi), "dphi": w[sl], "ddphi": np.full(n, rate)}


def _errors(theta, probe, omega_s):
    ar = make_arith("float64")
    r = rm.ct_recover([ar.encode(v) for v in theta], probe=probe, omega_s=omega_s, ar=ar)
    return r["omega0"] / W0 - 1, r["xi"] / XI - 1, r["e"] / E - 1


@pytest.mark.parametrize("probe", [1, 2])
def test_ct_recover_inverts_ct_theta_exactly(probe):
    ws = 2 * np.pi * 200
    theta = rm.ct_theta(probe=probe, omega0=W0, xi=XI, e=E, phi0=PHI0, omega_s=ws)
    ar = make_arith("float64")
    words = [ar.encode(v) for v in theta]
    r = rm.ct_recover(words, probe=probe, omega_s=ws, ar=ar)
    phi0 = rm.ct_phase(words, probe=probe, ar=ar)
    np.testing.assert_allclose([r["omega0"], r["xi"], r["e"], phi0], [W0, XI, E, PHI0],
                               rtol=1e-13)


def test_ar_poles_to_continuous_inverts_sampled_poles():
    theta = rm.dt_theta_ar(omega0=W0, xi=XI, fs=200.0)
    w0, xi = rm.ar_poles_to_continuous(theta, fs=200.0)
    np.testing.assert_allclose([w0, xi], [W0, XI], rtol=1e-12)


@pytest.mark.parametrize("method", ["zoh", "foh"])
@pytest.mark.parametrize("fs, cutoff_hz, tol", [(2000.0, 200.0, (0.005, 0.10, 0.01)),
                                                (200.0, 30.0, (0.01, 0.10, 0.05))])
def test_ct_reference_identifies_runup(fs, cutoff_hz, tol, method):
    cfg = chain.CtConfig(fs=fs, cutoff=2 * np.pi * cutoff_hz, method=method)
    theta = chain.ct_reference(jeffcott_runup(fs=fs), cfg)
    for probe in (1, 2):
        err = _errors(theta[-1, probe - 1], probe, cfg.cutoff)
        print(f"{method} fs={fs:g} svf={cutoff_hz:g} Hz probe {probe}: w0 {err[0]:+.3%} "
              f"xi {err[1]:+.2%} e {err[2]:+.3%}")
        assert all(abs(x) <= t for x, t in zip(err, tol)), err


def test_ct_kernel_chain_float64_identifies_runup_at_200hz():
    """The kernels themselves (dsp.chain over Float64Arith) on the whole 40 s record."""
    cfg = chain.CtConfig(fs=200.0, cutoff=2 * np.pi * 30)
    rec = jeffcott_runup(fs=200.0)
    _, theta = chain.ct_run(rec, cfg, ar=make_arith("float64"))
    np.testing.assert_allclose(theta[-1], chain.ct_reference(rec, cfg)[-1], rtol=1e-9)
    for probe in (1, 2):
        err = _errors(theta[-1, probe - 1], probe, cfg.cutoff)
        print(f"kernel chain 200 Hz probe {probe}: w0 {err[0]:+.3%} xi {err[1]:+.2%} "
              f"e {err[2]:+.3%}")
        assert abs(err[0]) <= 0.01 and abs(err[1]) <= 0.10 and abs(err[2]) <= 0.05


def test_paper_setting_200hz_svf_at_200hz_is_biased():
    """docs/design.md: the paper's literal 200 Hz SVF at 200 Hz sampling gives biased w0
    (~ -53%)."""
    cfg = chain.CtConfig(fs=200.0, cutoff=2 * np.pi * 200)
    theta = chain.ct_reference(jeffcott_runup(fs=200.0), cfg)
    err = _errors(theta[-1, 0], 1, cfg.cutoff)
    print(f"paper setting: w0 {err[0]:+.1%} xi {err[1]:+.0%} e {err[2]:+.1%}")
    assert err[0] < -0.3


@pytest.mark.parametrize("forcing, must_pass", [("unbalance", True), ("literal", False)])
def test_dt_ar_poles_identify_runup_at_200hz(forcing, must_pass):
    """Eq. (45)'s layout with the forcing lags f(k-1) (forcing_lags=True) over a run-up."""
    cfg = chain.DtConfig(fs=200.0, forcing=forcing, forcing_lags=True)
    theta = chain.dt_reference(jeffcott_runup(fs=200.0), cfg)
    w0, xi = rm.ar_poles_to_continuous(theta[-1, :, :2].T, fs=200.0)
    print(f"DT {forcing}: w0 {w0 / W0 - 1} xi {xi / XI - 1}")
    if must_pass:
        assert np.all(np.abs(w0 / W0 - 1) <= 0.01) and np.all(np.abs(xi / XI - 1) <= 0.10)
    else:                                   # eq. (45) as printed: recorded, not a target
        assert np.all(np.abs(w0 / W0 - 1) <= 0.02)


def test_dt_without_forcing_lags_biases_xi_over_a_runup():
    """Without the lags (the default front end's layout, identifiable at constant speed) the
    forcing coefficients stand for B(e^{jwT}) at the current speed, which a run-up sweeps, and
    lam = 1 averages over the sweep: w0 stays within 1 %, xi is biased (-21 %, recorded; the
    lagged layout gives -2.1 %).  docs/errata.md, eq. (45)."""
    cfg = chain.DtConfig(fs=200.0, forcing="unbalance")
    theta = chain.dt_reference(jeffcott_runup(fs=200.0), cfg)
    assert theta.shape[2] == rm.dt_dim(False) == 4
    w0, xi = rm.ar_poles_to_continuous(theta[-1, :, :2].T, fs=200.0)
    print(f"DT no lags: w0 {w0 / W0 - 1} xi {xi / XI - 1}")
    assert np.all(np.abs(w0 / W0 - 1) <= 0.01)
    assert np.all(np.abs(xi / XI - 1) <= 0.30)


def test_dt_forcing_lags_are_redundant_at_constant_speed():
    """At constant speed w, f1(k-1) = cos(wT) f1(k) + sin(wT) f2(k) and f2(k-1) = cos(wT) f2(k)
    - sin(wT) f1(k) (exact trigonometry, up to float64 rounding): the lagged layout's forcing
    columns have rank 2 (four columns), the unlagged layout's f1(k), f2(k) rank 2 (two)."""
    fs, w = 200.0, 2 * np.pi * 25.0
    phi = np.mod(w * np.arange(400) / fs + 0.3, 2 * np.pi)
    f1, f2 = (w / (2 * np.pi * 50)) ** 2 * np.cos(phi), (w / (2 * np.pi * 50)) ** 2 * np.sin(phi)
    s = np.linalg.svd(np.stack([f1[1:], f1[:-1], f2[1:], f2[:-1]], 1), compute_uv=False)
    assert s[2] / s[0] < 1e-13 and s[1] / s[0] > 0.1
    s = np.linalg.svd(np.stack([f1, f2], 1), compute_uv=False)
    assert s[1] / s[0] > 0.9


@pytest.mark.parametrize("forcing", rm.DT_FORCING)
@pytest.mark.parametrize("lags", [False, True])
def test_dt_kernel_chain_equals_reference(forcing, lags):
    rec = {k: v[3000:3300] for k, v in jeffcott_runup(fs=200.0).items()}
    cfg = chain.DtConfig(fs=200.0, forcing=forcing, p0=1e3, forcing_lags=lags)
    _, theta = chain.dt_run(rec, cfg, ar=make_arith("float64"))
    np.testing.assert_allclose(theta, chain.dt_reference(rec, cfg), rtol=1e-8, atol=1e-10)


def test_chain_bad_input_raises_valueerror_naming_channel():
    rec = {k: v[:20] for k, v in jeffcott_runup(fs=200.0, seconds=0.2).items()}
    ar = make_arith("float64")
    bad = dict(rec, y2=np.where(np.arange(len(rec["y2"])) == 3, np.nan, rec["y2"]))
    with pytest.raises(ValueError, match="y2"):
        chain.ct_run(bad, chain.CtConfig(), ar=ar)
    with pytest.raises(ValueError, match="phi"):
        chain.ct_run({k: v for k, v in rec.items() if k != "phi"}, chain.CtConfig(), ar=ar)
    with pytest.raises(ValueError, match="dphi"):
        chain.dt_run(dict(rec, dphi=rec["dphi"][:5]), chain.DtConfig(), ar=ar)
    with pytest.raises(ValueError, match="forcing"):
        chain.dt_init(chain.DtConfig(forcing="omega-dot"), ar=ar)
    with pytest.raises(ValueError, match="probe"):
        rm.ct_recover([0.0] * 4, probe=3, omega_s=1.0, ar=ar)


def test_ct_kernel_chain_batch_of_streams_equals_each_stream():
    runs = [jeffcott_runup(fs=200.0, rng=np.random.default_rng(s)) for s in (1, 2)]
    recs = [{k: v[3000:3080] for k, v in run.items()} for run in runs]
    batch = {k: np.stack([r[k] for r in recs], axis=-1) for k in recs[0]}
    cfg = chain.CtConfig(fs=200.0, cutoff=2 * np.pi * 30, p0=1e3)
    _, both = chain.ct_run(batch, cfg, ar=make_arith("c3x"))
    for s, rec in enumerate(recs):
        _, one = chain.ct_run(rec, cfg, ar=make_arith("c3x"))
        np.testing.assert_array_equal(both[..., s], one)
