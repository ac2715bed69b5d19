"""Signal features (dsp.signal_stats) against independent numpy / scipy references.

Oracles: the non-synchronous RMS of a signal built from known orders plus white noise of known
spread is the noise's RMS (Parseval; the noise is what the orders leave); the residual RMS and
kurtosis are numpy's root mean square and scipy.stats.kurtosis (Pearson, about zero) of the
same sequence; the chain's a-priori error is y(k) - psi(k)^T theta(k-1) recomputed with numpy
from the chain's own regressors and the previous sample's theta.

Bounds.  float64: a window of N = 200 running means rounds each update once or twice (u =
2**-53); the relative error of a mean of positive terms is <= 2 N u, of the ratio m4 / m2^2
<= 6 N u + 4 u (three means, a square, a reciprocal), i.e. < 1e-12 -- 1e-11 leaves a factor 4.
c3x (u = 2**-23, truncating stores): the same chain of operations, 1e-3 relative (N u = 2.4e-5
per mean; the sqrt and recip routines add a few u), a factor ~10 above the first-order bound.
"""

import math

import numpy as np
import pytest
from scipy import stats

from dsp.arith import make_arith
from dsp.chain import CtConfig, ct_init, ct_step
from dsp.orders import ORDERS_3X, order_amplitudes, order_products
from dsp.signal_stats import SIGNAL_NAMES, residual_powers, signal_window
from dsp.window_stats import window_run

FS, N = 200.0, 200


def _window_means(ar, words):
    return [ar.encode(window_run(ar.decode(w), n_window=N, ar=ar)[0]) for w in words]


def _features(fmt, y1, y2, eps1, eps2, phi):
    ar = make_arith(fmt)
    prods = order_products(ar.encode(y1), ar.encode(y2), ar.encode(phi), ar=ar, orders=ORDERS_3X)
    amps = order_amplitudes(_window_means(ar, prods), ar=ar)
    stds = [ar.encode(window_run(y, n_window=N, ar=ar)[1]) for y in (y1, y2)]
    res = _window_means(ar, residual_powers(ar.encode(eps1), ar.encode(eps2), ar=ar))
    words = signal_window(stds, amps, res, ar=ar, n_window=N)
    return dict(zip(SIGNAL_NAMES, (float(np.asarray(ar.decode(w)).ravel()[0]) for w in words)))


def _case(seed=7):
    rng = np.random.default_rng(seed)
    phi = np.mod(2 * math.pi * 25.0 * np.arange(N) / FS, 2 * math.pi)   # 25 whole turns
    noise = rng.normal(0.0, 0.8, (2, N))
    noise -= noise.mean(axis=1, keepdims=True)
    # the noise must carry no order power for Parseval to leave exactly it: project it out
    basis = np.stack([f(k * phi) for k in ORDERS_3X for f in (np.cos, np.sin)], 1)
    noise -= (basis @ np.linalg.lstsq(basis, noise.T, rcond=None)[0]).T
    y1 = 30 * np.cos(phi - 0.4) + 5 * np.cos(2 * phi + 1) + 2 * np.cos(3 * phi) + 4 + noise[0]
    y2 = 20 * np.sin(phi - 0.4) + 3 * np.cos(2 * phi - 0.3) + noise[1]
    eps1 = rng.normal(0.0, 0.3, N)                                 # Gaussian: kurtosis ~3
    eps2 = 0.05 * rng.normal(size=N) + np.where(np.arange(N) % 40 == 0, 2.0, 0.0)  # impulses
    return y1, y2, eps1, eps2, phi, noise


@pytest.mark.parametrize("fmt, rel", [("float64", 1e-11), ("c3x", 1e-3)])
def test_signal_window_matches_numpy_and_scipy(fmt, rel):
    y1, y2, eps1, eps2, phi, noise = _case()
    got = _features(fmt, y1, y2, eps1, eps2, phi)
    want = {"nonsync(y1)": np.sqrt(np.mean(noise[0] ** 2)),
            "nonsync(y2)": np.sqrt(np.mean(noise[1] ** 2)),
            "rms(eps1)": np.sqrt(np.mean(eps1 ** 2)), "rms(eps2)": np.sqrt(np.mean(eps2 ** 2)),
            "kurt(eps1)": stats.moment(eps1, 4, center=0) / stats.moment(eps1, 2, center=0) ** 2,
            "kurt(eps2)": stats.moment(eps2, 4, center=0) / stats.moment(eps2, 2, center=0) ** 2}
    for name in ("rms(eps1)", "rms(eps2)", "kurt(eps1)", "kurt(eps2)"):
        assert got[name] == pytest.approx(want[name], rel=rel), name
    # the non-synchronous RMS is a difference of powers: its error is relative to the probe's
    # whole RMS (~25 um), not to the small remainder
    for name, y in (("nonsync(y1)", y1), ("nonsync(y2)", y2)):
        power_err = abs(got[name] ** 2 - want[name] ** 2)
        assert power_err <= max(rel, 1e-9) * 10 * np.var(y), (name, got[name], want[name])
    # Gaussian residual ~3, impulsive residual far above (the bearing-defect signature)
    assert 2.0 < got["kurt(eps1)"] < 4.0 and got["kurt(eps2)"] > 10.0
    assert want["kurt(eps1)"] == pytest.approx(stats.kurtosis(eps1, fisher=False), rel=0.05)


def test_pure_orders_leave_no_non_synchronous_power():
    y1, y2, eps1, eps2, phi, _ = _case()
    clean = _features("float64", _orders_only(y1, phi) + 4.0, _orders_only(y2, phi), eps1,
                      eps2, phi)
    assert clean["nonsync(y1)"] < 1e-6 and clean["nonsync(y2)"] < 1e-6


def _orders_only(y, phi):
    basis = np.stack([f(k * phi) for k in ORDERS_3X for f in (np.cos, np.sin)], 1)
    yc = y - y.mean()
    return basis @ np.linalg.lstsq(basis, yc, rcond=None)[0]


def test_silent_residual_gives_zero_kurtosis_not_a_division_by_zero():
    y1, y2, _, _, phi, _ = _case()
    zero = np.zeros(N)
    for fmt in ("float64", "c3x"):
        got = _features(fmt, y1, y2, zero, zero, phi)
        assert got["rms(eps1)"] == 0.0 and got["kurt(eps1)"] == 0.0


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
def test_chain_residual_is_the_a_priori_error(fmt):
    """eps_i(k) the chain leaves = y_f(k) - psi(k)^T theta(k-1), recomputed with numpy from the
    regressors (the SVF outputs) and the theta of the sample before."""
    ar = make_arith(fmt)
    cfg = CtConfig(fs=FS, cutoff=2 * math.pi * 30, lam=0.995, p0=1e3, rls_form="ud")
    st = ct_init(cfg, ar=ar)
    rng = np.random.default_rng(2)
    omega = 2 * math.pi * 25.0
    for k in range(300):
        phi = (omega * k / FS) % (2 * math.pi)
        y1 = 10 * math.cos(omega * k / FS) + rng.normal(0, 0.3)
        x = {"y1": ar.encode(y1), "y2": ar.encode(0.5 * y1), "phi": ar.encode(phi),
             "dphi": ar.encode(omega), "ddphi": ar.encode(0.0)}
        theta_before = [[float(ar.decode(w)) for w in r.theta] for r in st["rls"]]
        svf_before = {key: [float(ar.decode(w)) for w in st["svf"][key]] for key in st["svf"]}
        st = ct_step(st, x, ar=ar)
        for i, key in enumerate(("y1", "y2")):
            out = svf_before[key]               # the SVF's output is its state entering the step
            uc, us = svf_before["uc"][0], svf_before["us"][0]
            psi = np.array([out[2], out[1], uc, us])
            want = out[0] - psi @ np.array(theta_before[i])
            got = float(ar.decode(st["eps"][i]))
            # float64: a 4-term dot product, 8 u of the terms; c3x adds its truncations
            scale = abs(out[0]) + np.abs(psi * theta_before[i]).sum()
            tol = (8 * 2.0 ** -53 if fmt == "float64" else 16 * 2.0 ** -23) * scale + 1e-300
            assert abs(got - want) <= tol, (k, i, got, want)
