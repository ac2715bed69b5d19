"""Signal features (dsp.signal_stats, dsp.window_stats.range_update) against numpy / scipy.

Oracles: the non-synchronous RMS of a signal built from a DC, known orders and white noise of
known spread (the noise projected off the DC and the orders) is the noise's RMS (what the joint
least-squares fit of dsp.orders leaves); the residual's crest
factor is numpy's max |e - mean| / std (ddof 1) of the same sequence; the range lanes are
numpy's max and min (exact: comparisons and copies do not round); the chain's a-priori error is
y(k) - psi(k)^T theta(k-1) recomputed with numpy from the chain's own regressors and the
previous sample's theta.

Bounds.  float64: a window of N = 200 Welford updates gives the mean and std to a relative
2 N u (u = 2**-53; Chan, Golub & LeVeque 1983), the crest's subtraction, recip and product add
4 u: < 1e-12 -- 1e-11 leaves a factor ~10.  c3x (u = 2**-23, truncating stores): the same
chain, 1e-3 relative (N u = 2.4e-5 per running statistic; sqrt and recip add a few u), a factor
~10 above the first-order bound.
"""

import math

import numpy as np
import pytest

from dsp.band import MOMENT_NAMES
from dsp.chain import CtConfig, ct_init, ct_step
from dsp.formats import make_arith
from dsp.orders import ORDERS_SIGNAL, lane_names, order_fit, order_lanes, order_offsets
from dsp.signal_stats import SIGNAL_NAMES, signal_window
from dsp.window_stats import mean_update, range_run, window_inverse, window_run

FS, N = 200.0, 200


def _powers(ar, y1, y2, phi):
    """The order fit's residual powers (dsp.orders, ½X-3X) over the window."""
    means = [ar.encode(0.0)] * len(lane_names(ORDERS_SIGNAL, residual=True))
    offsets = [ar.encode(0.0)] * 2
    turn = np.concatenate([[0], np.cumsum(np.diff(phi) < 0)])        # revolutions so far
    for n in range(N):
        w1, w2 = ar.encode(y1[n]), ar.encode(y2[n])
        offsets = order_offsets(offsets, w1, w2, n == 0, ar=ar)
        half = ar.encode(phi[n] / 2 + math.pi * (turn[n] % 2))
        words = order_lanes(w1, w2, offsets, ar.encode(phi[n]), ar=ar, orders=ORDERS_SIGNAL,
                            residual=True, half=half)
        inv = window_inverse(n + 1, ar=ar)
        means = [mean_update(m, w, inv, ar=ar) for m, w in zip(means, words)]
    return order_fit(means, ar=ar, orders=ORDERS_SIGNAL, residual=True)[1]


def _features(fmt, y1, y2, eps1, eps2, phi):
    ar = make_arith(fmt)
    stats = [window_run(v, n_window=N, ar=ar) for v in (eps1, eps2)]
    ranges = [range_run(e, n_window=N, ar=ar) for e in (eps1, eps2)]
    enc = lambda v: ar.encode(v[0])                                     # noqa: E731
    moments = [ar.encode(0.0)] * len(MOMENT_NAMES)      # a silent band (tests/test_band.py)
    words = signal_window(_powers(ar, y1, y2, phi), [enc(stats[0][0]), enc(stats[1][0])],
                          [enc(stats[0][1]), enc(stats[1][1])],
                          [enc(r[0]) for r in ranges], [enc(r[1]) for r in ranges], moments,
                          ar=ar)
    return dict(zip(SIGNAL_NAMES, (float(np.asarray(ar.decode(w)).ravel()[0]) for w in words)))


def _case(seed=7):
    rng = np.random.default_rng(seed)
    ang = 2 * math.pi * 25.0 * np.arange(N) / FS                        # 25 whole turns
    phi = np.mod(ang, 2 * math.pi)
    noise = rng.normal(0.0, 0.8, (2, N))
    noise -= noise.mean(axis=1, keepdims=True)
    # the noise must carry no DC or order power for the fit to leave exactly it: project it out
    basis = _basis(ang)
    noise -= (basis @ np.linalg.lstsq(basis, noise.T, rcond=None)[0]).T
    y1 = 30 * np.cos(phi - 0.4) + 5 * np.cos(2 * phi + 1) + 2 * np.cos(3 * phi) + 4 + noise[0]
    y2 = 20 * np.sin(phi - 0.4) + 3 * np.cos(2 * phi - 0.3) + noise[1]
    eps1 = rng.normal(0.0, 0.3, N)                                 # Gaussian: kurtosis ~3
    eps2 = 0.05 * rng.normal(size=N) + np.where(np.arange(N) % 40 == 0, 2.0, 0.0)  # impulses
    return y1, y2, eps1, eps2, phi, noise


@pytest.mark.parametrize("fmt, rel", [("float64", 1e-11), ("c3x", 1e-3)])
def test_signal_window_matches_numpy(fmt, rel):
    y1, y2, eps1, eps2, phi, noise = _case()
    got = _features(fmt, y1, y2, eps1 + 5.0, eps2 - 3.0, phi)       # a residual bias too
    crest = lambda e: np.max(np.abs(e - e.mean())) / e.std(ddof=1)    # noqa: E731
    assert got["crest(eps1)"] == pytest.approx(crest(eps1), rel=rel)
    assert got["crest(eps2)"] == pytest.approx(crest(eps2), rel=rel)
    # the non-synchronous RMS is a difference of powers: its error is relative to the probe's
    # whole RMS (~25 um), not to the small remainder
    for name, y, nz in (("nonsync(y1)", y1, noise[0]), ("nonsync(y2)", y2, noise[1])):
        want = np.sqrt(np.mean(nz ** 2))
        assert abs(got[name] ** 2 - want ** 2) <= max(rel, 1e-9) * 10 * np.var(y), (name, got)
    # Gaussian residual ~3, impulsive residual far above (the bearing-defect signature), and
    # the crest is about the mean: the bias changes nothing
    assert 2.0 < got["crest(eps1)"] < 4.0 and got["crest(eps2)"] > 5.0
    assert got["crest(eps1)"] == pytest.approx(_features(fmt, y1, y2, eps1, eps2, phi)
                                               ["crest(eps1)"], rel=10 * rel)


@pytest.mark.parametrize("fmt", ["float64", "c3x", "ieee32"])
def test_range_lanes_are_numpys_max_and_min(fmt):
    """Max and min do not round: the range lanes equal numpy's on the encoded words, window by
    window, the first sample of each window restarting them."""
    ar = make_arith(fmt)
    x = np.random.default_rng(5).normal(size=(3 * N, 4)) * 3.0 + np.arange(4)
    words = np.asarray(ar.decode(ar.encode(x)), dtype=np.float64)
    hi, lo = range_run(x, n_window=N, ar=ar)
    blocks = words.reshape(3, N, 4)
    np.testing.assert_array_equal(hi, blocks.max(axis=1))
    np.testing.assert_array_equal(lo, blocks.min(axis=1))


def test_pure_orders_leave_no_non_synchronous_power():
    y1, y2, eps1, eps2, phi, _ = _case()
    clean = _features("float64", _orders_only(y1, phi) + 4.0, _orders_only(y2, phi), eps1,
                      eps2, phi)
    # the residual power is var - the fitted power: a difference of ~var, rounded to a few
    # N u var (the running means), so its sqrt is at rounding level, sqrt(10 N u var)
    for name, y in (("nonsync(y1)", y1), ("nonsync(y2)", y2)):
        assert clean[name] < math.sqrt(10 * N * 2.0 ** -53 * np.var(y)), (name, clean)


def _basis(ang):
    """[1, cos k ang, sin k ang], k = ½ .. 3, of the continuous angle."""
    return np.stack([np.ones_like(ang)] + [f(k * ang) for k in ORDERS_SIGNAL
                                           for f in (np.cos, np.sin)], 1)


def _orders_only(y, phi):
    ang = phi + 2 * math.pi * np.concatenate([[0], np.cumsum(np.diff(phi) < 0)])
    basis = _basis(ang)
    return basis @ np.linalg.lstsq(basis, y, rcond=None)[0]


def test_silent_residual_gives_zero_crest_not_a_division_by_zero():
    y1, y2, _, _, phi, _ = _case()
    zero = np.zeros(N)
    for fmt in ("float64", "c3x"):
        got = _features(fmt, y1, y2, zero, zero, phi)
        assert got["crest(eps1)"] == 0.0 and got["crest(eps2)"] == 0.0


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
