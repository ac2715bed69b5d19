"""An independent float64 reference of the window-feature pipeline, from the docs' definitions.

Plain numpy / scipy; nothing from dsp/, firmware_model/ or host/ (a recording is read through
its plain arrays t0, fs, y1, y2, keyphasor).  What it computes, and where it is defined:

* keyphasor (docs/recording-format.md, dsp/keyphasor.py's docstring): a pulse belongs to the
  sample interval (t_{k-1}, t_k]; from the accepted pulse times tau_i, period_i = tau_i -
  tau_{i-1} from the second pulse on (the first only starts the count: omega = 0 and phi = 0
  until the second; before the first pulse the phase runs from t0 - T, the firmware's "since"
  starting at 0 one sample before t0), omega_i = 2 pi / period_i,
  domega_i = (omega_i - omega_{i-1}) / ((period_i + period_{i-1}) / 2) from the third pulse on;
  at sample k, s = t_k - tau_last,
  phi = omega s + domega s^2 / 2, phi' = omega + domega s, phi'' = domega; a pulse sooner than
  3/4 of the last period after three accepted ones is a glitch (ignored); the half angle is
  phi / 2 + pi (accepted pulses mod 2);
* SVF (docs/design.md "SVF and sample rate"): the 4th-order Butterworth 1 / f(s / ws) with
  states the filtered signal's normalised derivatives y^(j) / ws^j, discretised exactly for a
  zero-order-hold input -- here as one transfer function s^j / f(s) per state, ZOH-discretised
  by scipy.signal.cont2discrete and run by scipy.signal.lfilter; the output at k is the state
  before the input u(k) enters it;
* CT model (dsp/rotor_models.py, docs/errata.md): u_c = a sin phi + w^2 cos phi, u_s = a cos phi
  - w^2 sin phi (w = phi' / ws, a = phi'' / ws^2) filtered by the SVF; regressor [y'', y',
  u_c, u_s] (filtered, normalised), regressand the filtered y; w0 = ws / sqrt|theta_0|,
  xi = -theta_1 / (2 sqrt|theta_0|), e = sqrt(theta_2^2 + theta_3^2) / |theta_0|, e the two
  probes' mean;
* DT model (eqs. 45-47 without the forcing lags): f1, f2 = (phi' / w_ref)^2 (cos phi, sin phi),
  regressor [y(k-1), y(k-2), f1(k), f2(k)] (zero before the record), regressand y(k);
* RLS: textbook exponentially weighted least squares in covariance form (P itself), theta(0) =
  0, P(0) = p0 I; eps(k) = y(k) - psi(k)^T theta(k-1), the a-priori error;
* windows (host/features.py, dsp/window_stats.py, dsp/orders.py, dsp/signal_stats.py):
  consecutive blocks of N samples from the end of the settling time; mean and sample std of
  each coefficient and of y1, y2, eps1, eps2; order amplitudes sqrt(a_k^2 + b_k^2) of the
  joint least-squares fit of y on the sampled basis [1, cos k phi, sin k phi], k = 1/2 (the
  half angle), 1, 2, 3, by numpy.linalg.lstsq (SVD) -- not the firmware's normal equations
  from harmonic means and Cholesky (dsp/orders.py); nonsync = sqrt(max(2^-100, mean(e^2)))
  of that fit's residual e; crest(eps) = max(max - mean, mean - min) / std (0 for std = 0);
* band (dsp/band.py's docstring): each probe through scipy.signal.butter(1, (55, 95) Hz,
  'bandpass', fs) by scipy.signal.lfilter from the record's first sample, zero initial state;
  per window band_rms = sqrt(mean(b^2)) (about zero) and kurt = scipy.stats.kurtosis(b,
  fisher=False) (Pearson, population moments about the window mean; 0 for var <= 2^-40).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal
import scipy.stats

__all__ = ["keyphasor", "svf_states", "rls", "ct_lanes", "dt_lanes", "order_fit", "band",
           "window_features", "features", "feature_names", "BAND_HZ"]

_ORDERS = (0.5, 1, 2, 3)
_POWER_FLOOR = 2.0 ** -100
BAND_HZ = (55.0, 95.0)
_VAR_FLOOR = 2.0 ** -40


def band(y: np.ndarray, fs: float) -> np.ndarray:
    """The probe's band output b (K,): scipy's Butterworth band-pass by lfilter."""
    num, den = scipy.signal.butter(1, BAND_HZ, btype="bandpass", fs=fs)
    return scipy.signal.lfilter(num, den, y)


def keyphasor(t0: float, fs: float, n: int, pulses: np.ndarray) -> dict:
    """phi, dphi, ddphi, half, valid (K,) at the n sample instants from the pulse times."""
    t_s = 1.0 / fs
    t = t0 + np.arange(n) * t_s
    rows = np.searchsorted(t, np.asarray(pulses, dtype=np.float64), side="left")
    last, period, omega, domega, count = t0 - t_s, 0.0, 0.0, 0.0, 0
    events = []                                   # (row, tau, omega, domega, count)
    for row, tau in zip(rows, pulses):
        if row >= n:
            break
        p_new = tau - last
        if count >= 3 and p_new < 0.75 * period:
            continue                              # a glitch
        if count == 0:                            # the first pulse only starts the count
            last, count = tau, 1
            events.append((row, tau, omega, domega, count))
            continue
        w_new = 2.0 * math.pi / p_new
        if count >= 2:
            domega = (w_new - omega) / (0.5 * (p_new + period))
        last, period, omega, count = tau, p_new, w_new, count + 1
        events.append((row, tau, omega, domega, count))
    idx = np.zeros(n, dtype=np.int64)             # which event holds at each sample (0: none)
    for j, (row, *_rest) in enumerate(events, start=1):
        idx[row:] = j
    table = np.array([(t0 - t_s, 0.0, 0.0, 0)] + [e[1:] for e in events])
    tau, w, dw, cnt = (table[idx, c] for c in range(4))
    s = t - tau
    phi = s * (w + 0.5 * dw * s)
    return {"phi": phi, "dphi": w + dw * s, "ddphi": dw, "half": 0.5 * phi + math.pi * (cnt % 2),
            "valid": cnt >= 3}


def svf_states(u: np.ndarray, *, cutoff: float, fs: float, order: int = 4) -> np.ndarray:
    """(K, order) ZOH-discretised SVF states y_F^(j) / cutoff^j of input u."""
    _, den = scipy.signal.butter(order, 1.0, analog=True)
    out = np.empty((len(u), order))
    for j in range(order):
        num = np.concatenate([[den[-1]], np.zeros(j)])        # s^j f0 / f(s): unit DC gain
        bd, ad, _ = scipy.signal.cont2discrete((num, den), cutoff / fs, method="zoh")
        out[:, j] = scipy.signal.lfilter(np.ravel(bd), ad, u)
    return out


def rls(psi: np.ndarray, y: np.ndarray, *, lam: float, p0: float) -> dict:
    """Covariance-form RLS: theta (K, d) after each sample, eps (K,) a priori, cond (K,) the
    2-norm condition number of P after each sample, and scale (K,) = |y| + |psi| |theta(k-1)|
    (what the a-priori error's rounding is relative to)."""
    k_len, d = psi.shape
    theta, p = np.zeros(d), p0 * np.eye(d)
    out = {k: np.empty(k_len) for k in ("eps", "cond", "scale")}
    out["theta"] = np.empty((k_len, d))
    for k in range(k_len):
        x = psi[k]
        e = y[k] - x @ theta
        out["scale"][k] = abs(y[k]) + np.linalg.norm(x) * np.linalg.norm(theta)
        px = p @ x
        gain = px / (lam + x @ px)
        theta = theta + gain * e
        p = (p - np.outer(gain, px)) / lam
        p = 0.5 * (p + p.T)
        out["theta"][k], out["eps"][k] = theta, e
        out["cond"][k] = np.linalg.cond(p)
    return out


def ct_lanes(y1, y2, kp: dict, *, cutoff: float, fs: float, lam: float, p0: float) -> dict:
    """CT model: per-sample omega01, omega02, xi1, xi2, e (K, 5), eps (K, 2), cond (K, 2)."""
    w, a = kp["dphi"] / cutoff, kp["ddphi"] / cutoff ** 2
    s, c = np.sin(kp["phi"]), np.cos(kp["phi"])
    uc = svf_states(a * s + w * w * c, cutoff=cutoff, fs=fs)[:, 0]
    us = svf_states(a * c - w * w * s, cutoff=cutoff, fs=fs)[:, 0]
    fits = []
    for y in (y1, y2):
        f = svf_states(y, cutoff=cutoff, fs=fs)
        fits.append(rls(np.column_stack([f[:, 2], f[:, 1], uc, us]), f[:, 0], lam=lam, p0=p0))
    w0, xi, e = [], [], []
    with np.errstate(divide="ignore", invalid="ignore"):     # theta(0) = 0 before any data
        for fit in fits:
            th = fit["theta"]
            a1 = np.abs(th[:, 0])
            w0.append(cutoff / np.sqrt(a1))
            xi.append(-th[:, 1] / (2.0 * np.sqrt(a1)))
            e.append(np.hypot(th[:, 2], th[:, 3]) / a1)
    coef = np.column_stack([w0[0], w0[1], xi[0], xi[1], 0.5 * (e[0] + e[1])])
    return {"coef": coef, **_stacked(fits)}


def dt_lanes(y1, y2, kp: dict, *, omega_ref: float, lam: float, p0: float) -> dict:
    """DT model (unbalance forcing, no lags): theta of probe 1 then 2 (K, 8), eps, cond."""
    amp = (kp["dphi"] / omega_ref) ** 2
    f1, f2 = amp * np.cos(kp["phi"]), amp * np.sin(kp["phi"])
    fits = []
    for y in (y1, y2):
        lag1, lag2 = np.concatenate([[0.0], y[:-1]]), np.concatenate([[0.0, 0.0], y[:-2]])
        fits.append(rls(np.column_stack([lag1, lag2, f1, f2]), y, lam=lam, p0=p0))
    return {"coef": np.column_stack([f["theta"] for f in fits]), **_stacked(fits)}


def _stacked(fits: list) -> dict:
    """Both probes' RLS outputs: theta (K, 2, d), eps, cond, scale (K, 2)."""
    return {k: np.stack([f[k] for f in fits], axis=1) for k in ("theta", "eps", "cond", "scale")}


def order_fit(y: np.ndarray, half: np.ndarray, phi: np.ndarray) -> dict:
    """The window's joint least-squares fit of y on [1, cos k phi, sin k phi] (numpy lstsq):
    amplitudes (K,), the residual RMS, and the scales its rounding is relative to -- ``ginv``
    ||G~^-1||_2 of the centred Gram matrix (the basis' covariance), ``span`` max |y - y_0|
    (the signal about its first sample), ``xnorm`` the coefficients' 2-norm."""
    basis = np.column_stack([np.ones_like(phi)] + [f(half if k == 0.5 else k * phi)
                                                   for k in _ORDERS for f in (np.cos, np.sin)])
    x = np.linalg.lstsq(basis, y, rcond=None)[0]
    e = y - basis @ x
    gram = np.cov(basis[:, 1:].T, bias=True)
    return {"amps": np.hypot(x[1::2], x[2::2]), "rms": math.sqrt(max(_POWER_FLOOR,
                                                                      np.mean(e ** 2))),
            "ginv": 1.0 / np.linalg.eigvalsh(gram).min(), "span": np.abs(y - y[0]).max(),
            "xnorm": float(np.linalg.norm(x[1:]))}


def window_features(coef, y1, y2, eps, half, phi, bands, *, start: int, window: int,
                    n_windows: int) -> tuple[np.ndarray, np.ndarray]:
    """(W, F) features of ``n_windows`` consecutive windows from sample ``start``, and the
    order fits' scales (W, 2 probes, 3: ginv, span, xnorm; :func:`order_fit`); ``bands`` (K,
    2) the probes' band outputs (:func:`band`)."""
    lanes = np.column_stack([coef, y1, y2, eps])
    rows, scales = [], []
    for w in range(n_windows):
        sl = slice(start + w * window, start + (w + 1) * window)
        x = lanes[sl]
        stats = np.column_stack([x.mean(axis=0), x.std(axis=0, ddof=1)]).ravel()
        fits = [order_fit(y[sl], half[sl], phi[sl]) for y in (y1, y2)]
        amps = np.column_stack([f["amps"] for f in fits]).ravel()     # order-major, probe
        nonsync = [f["rms"] for f in fits]
        scales.append([[f["ginv"], f["span"], f["xnorm"]] for f in fits])
        crest = []
        for e in eps[sl].T:
            mu, sd = e.mean(), e.std(ddof=1)
            crest.append(max(e.max() - mu, mu - e.min()) / sd if sd > 0 else 0.0)
        b = bands[sl]
        rms = np.sqrt(np.mean(b ** 2, axis=0))
        kurt = [scipy.stats.kurtosis(v, fisher=False) if np.var(v) > _VAR_FLOOR else 0.0
                for v in b.T]
        rows.append(np.concatenate([stats, amps, nonsync, crest, rms, kurt]))
    return np.array(rows), np.array(scales)


def features(rec, model: str, *, window: int, settle: int, n_windows: int, cutoff: float,
             omega_ref: float, lam: float, p0: float) -> dict:
    """Window features (W, F) of a recording, with the per-sample lanes, P's condition and the
    order fits' scales (``fits``)."""
    y1, y2 = np.asarray(rec.y1, dtype=np.float64), np.asarray(rec.y2, dtype=np.float64)
    kp = keyphasor(rec.t0, rec.fs, len(y1), np.asarray(rec.keyphasor, dtype=np.float64))
    if model == "ct":
        lanes = ct_lanes(y1, y2, kp, cutoff=cutoff, fs=rec.fs, lam=lam, p0=p0)
    else:
        lanes = dt_lanes(y1, y2, kp, omega_ref=omega_ref, lam=lam, p0=p0)
    bands = np.column_stack([band(y, rec.fs) for y in (y1, y2)])
    x, fits = window_features(lanes["coef"], y1, y2, lanes["eps"], kp["half"], kp["phi"], bands,
                              start=settle, window=window, n_windows=n_windows)
    return {"x": x, "fits": fits, "kp": kp, "band": bands, "y": np.column_stack([y1, y2]),
            **lanes}


def feature_names(model: str) -> tuple[str, ...]:
    """The feature names in the documented order (docs/tables.md, host/features.py)."""
    coef = (("omega01", "omega02", "xi1", "xi2", "e") if model == "ct" else
            tuple(f"{p}_{i}" for i in (1, 2) for p in ("a1", "a2", "b1", "b2")))
    lanes = coef + ("y1", "y2", "eps1", "eps2")
    stats = tuple(f"{s}({c})" for c in lanes for s in ("mean", "std"))
    amps = tuple(f"amp(y{i},{k:g}X)" for k in _ORDERS for i in (1, 2))
    return stats + amps + ("nonsync(y1)", "nonsync(y2)", "crest(eps1)", "crest(eps2)",
                           "band_rms(y1)", "band_rms(y2)", "kurt(y1)", "kurt(y2)")
