"""The float64 feature pipeline end to end against an independent numpy/scipy reference.

host.features.extract (float64, what training sees) and the firmware model (Target, fmt
float64; its compiled tapes and its counting path), both through the ideal front end (exact
micrometres and pulse times, so the reference needs no ADC), are held, window
by window and feature by feature, against tests/reference_pipeline.py -- written from the
docs' definitions without dsp/, firmware_model/ or host/ code: transfer-function SVF (scipy
lfilter), covariance-form RLS instead of the product's UD form, its own regressors,
coefficient recovery, keyphasor from the pulse times, numpy window statistics and the orders
by numpy.linalg.lstsq on the sampled basis [1, cos k phi, sin k phi] per window (the product
solves the normal equations from harmonic means by Cholesky).  A shared bug in regressor
layout, window alignment, order amplitudes or feature order makes an O(1) difference.

Bounds (first order, u = 2^-53; each group's error is measured relative to the scale its
rounding is relative to, so that a feature near zero is not judged by its own size):

* coefficients.  The two RLS forms run the same recursion with different roundings, (4d + 10)
  u per sample each (docs/bit_accuracy.md's count for the UD form, the larger); an error
  injected at a sample moves theta by kappa(P) times its size and is forgotten at the rate
  1 - lam, so ||d theta|| / ||theta|| <= eps_theta = kappa u (2 (4d + 10) M + 2 c_svf), M =
  1 / (1 - lam) the memory, kappa the largest 2-norm condition number of P over the record (the
  reference's).  The SVF term: the product's state-space filter and the reference's transfer
  functions each round (2n + 1) times per sample, amplified by the recursion's l1 gain G =
  sum |h_k| of 1 / a(z): c_svf = 2 (2n + 1) G per regressor, a perturbation of the problem
  (kappa times, no memory factor).  A coefficient c(theta) then moves by |dc| <= cond_c |c|
  eps_theta, cond_c = ||grad c|| ||theta|| / |c| (w0: ||theta|| / (2 |t0|); xi: ||theta||
  sqrt(1 / (4 t0^2) + 1 / t1^2); e: ||theta|| sqrt(1 / t0^2 + 1 / (t2^2 + t3^2)); DT theta_j:
  ||theta|| / |t_j|; e, the probes' mean: the mean of their |e_i| cond_i).  A window mean
  and std move by at most the lane's largest error (|std(a) - std(b)| <= std(a - b) <=
  sqrt(N / (N - 1)) max |a - b|), so the metric is |d feature| / max_window(|c| cond_c) <=
  sqrt(N / (N - 1)) eps_theta + 10 N u.
* probe lanes (mean, std of y1, y2): the same samples; Welford's mean (N + 1) / 2 * 3u max|y|
  and std 4 N u (sigma + |mean|) (Chan, Golub & LeVeque 1983), numpy's <= N u: metric
  |d| / max|y| <= 10 N u.
* residual lanes (mean, std of eps) and crest: eps = y - psi^T theta(k-1) moves by
  ||psi|| ||d theta|| + (d + 1) u (|y| + ||psi|| ||theta||): metric |d| / max(|y| + ||psi||
  ||theta||) <= sqrt(N / (N - 1)) (eps_theta + (d + 1) u) + 10 N u = eps_res; the crest
  max|eps - mu| / sigma moves by (2 + crest) max|d eps| / sigma: metric |d crest| sigma /
  ((2 + crest) max scale) <= eps_res.
* order amplitudes, the joint least-squares fit of [1, cos k phi, sin k phi] (k = ½..3, D = 8
  basis functions besides the constant): the product's phase accumulates the sample period for
  up to m samples since the pulse ((m + 8) u relative with the speed's reciprocal and the
  extrapolation), k <= 3 multiplies it, sin/cos and at most 5 angle additions add 18 u: each
  basis value is within eps_b = (3 (m + 8) phi_max + 18) u.  The window means round by W =
  (N + 1) / 2 * 3 u of their scale (tests/test_orders.py), the Cholesky solve by D (D + 1) u
  of G's: the centred Gram moves by eps_G = 2 eps_b + 3 W + D (D + 1) u per entry, the
  right-hand side by 2 S (eps_b + W) (S = max |y - y_0| of the window, the DC-free signal's
  span), so ||dx|| <= ||G~^-1|| (sqrt(D) 2 S (eps_b + W) + D eps_G ||x||) (a perturbed SPD
  system); the reference's SVD solve is backward stable to the same order (a factor 2):
  metric |dA| / (||G~^-1|| (S + ||x||)) <= 2 (2 sqrt(D) (eps_b + W) + D eps_G) = eps_ord,
  ||G~^-1||, S, ||x|| the reference's (reference_pipeline.order_fit).
* nonsync^2 = var(y') - ||L^-1 r~||^2 (the fit's residual power): var's lane moves by 3 W S^2,
  the fitted power by 2 ||x|| ||dr~|| + ||x||^2 ||dG~||: metric |d nonsync^2| / ((1 +
  ||G~^-1||) (S + ||x||)^2) <= eps_ord + 3 W.

* band (dsp.band: the firmware's closed-form design and direct form II transposed biquad;
  the reference's scipy butter and lfilter, also transposed form II).  Per sample each side
  rounds 6 times (g x, b, a1 b, z1', a2 b, z2') relative to at most M = max(|g y| + |b| (1 +
  |a1| + |a2|) + |z1| + |z2|) over the record (the states carry the probe's DC image, g y), an
  error injected into the state and amplified by its l1 gain G = sum_j ||A^j||_inf (A the
  state matrix [[-a1, 1], [-a2, 0]]); the output adds 2 u (|g y| + |b|); and each side's
  coefficients are within 8 u of the exact design (tan, products, a quotient), which moves b
  by <= 16 u (1 + G (|a1| + |a2|)) max |b| (the numerator's zeros are exact on both sides:
  taps g and -g, so the DC enters no coefficient error).  So |db| <= E = 2 (6 G u M + 2 u
  max(|g y| + |b|)) + 16 u (1 + G (|a1| + |a2|)) max |b| per sample.  Per window (B = max|b|,
  D = max|b - m1|, m_j the raw moments, W = (N + 1) / 2 * 3 u + N u: the firmware's running
  means of b^j round by W B^j, numpy's sums by N u): band_rms^2 = m2 moves by 2 B E + W B^2,
  band_rms by that / (2 band_rms) + 4 u band_rms (sqrt); mu4 by 8 D^3 E (b - m1 moves by <= 2
  E) + W sum_j |d mu4 / d m_j| B^j + 8 u R4 (eq. 5's terms, R4 their magnitudes), var by 4 D E
  + W (B^2 + 2 |m1| B) + 4 u (m2 + m1^2), kurt = mu4 / var^2 by kurt (d mu4 / mu4 + 2 d var /
  var) + 4 u kurt: each metric is the error over its bound, <= 1.

Measured (rotor kit, all six conditions, fan normal and looseness; printed with -s): see the
REFPIPE lines and docs/bit_accuracy.md "End-to-end reference".
"""

import math

import numpy as np
import pytest
import scipy.signal

from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S, default_config, extract
from host.sim import CONDITIONS, simulate

import reference_pipeline as ref

U = 2.0 ** -53
WINDOWS = 3
CASES = [("rotor-kit", c) for c in CONDITIONS] + [("fan", "normal"), ("fan", "looseness")]
SEED = 1
ENGINES = ("auto", "counting")
"""The firmware's compiled tapes (what 'auto' picks for float64) and its sample-by-sample path."""


@pytest.fixture(scope="module", params=["ct", "dt"])
def run(request):
    """One model: the recordings, host and firmware features, the references."""
    model = request.param
    cfg = default_config(model)
    settle = int(round(SETTLE_S * cfg.fs))
    seconds = (settle + WINDOWS * cfg.window) / cfg.fs
    recs = [simulate(rig, cond, seconds=seconds, seed=SEED) for rig, cond in CASES]
    host = extract(recs, cfg, card=TargetConfig(frontend="ideal"))
    firmware = {}
    for engine in ENGINES:
        trace = Target(TargetConfig(fmt="float64", frontend="ideal", settle_s=SETTLE_S,
                                    engine=engine)).run(recs, fdi=cfg)
        firmware[engine] = [np.array([w.features for w in trace.windows if w.stream == i])
                            for i in range(len(recs))]
    refs = [ref.features(r, model, window=cfg.window, settle=settle, n_windows=WINDOWS,
                         cutoff=cfg.svf_cutoff, omega_ref=cfg.omega_ref, lam=cfg.lam,
                         p0=cfg.p0) for r in recs]
    return dict(model=model, cfg=cfg, settle=settle, recs=recs, host=host, firmware=firmware,
                refs=refs)


def _svf_gain(cfg) -> float:
    """l1 norm of the impulse response of 1 / a(z), a(z) the ZOH SVF's denominator."""
    _, den = scipy.signal.butter(cfg.svf_order, 1.0, analog=True)
    _, ad, _ = scipy.signal.cont2discrete(([1.0], den), cfg.svf_cutoff / cfg.fs, method="zoh")
    impulse = np.zeros(2000)
    impulse[0] = 1.0
    return float(np.sum(np.abs(scipy.signal.lfilter([1.0], ad, impulse))))


def _coefficient_scale(model: str, theta: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """(K, C) |c| cond_c: what a normwise relative error of theta moves each coefficient by
    (CT e, the probes' mean: the mean of their |e_i| cond_i)."""
    norm = np.linalg.norm(theta, axis=2)                          # (K, 2)
    t = theta
    if model == "dt":
        return np.abs(coef) * (norm[:, :, None] / np.abs(t)).reshape(len(t), -1)
    w0 = norm / (2.0 * np.abs(t[..., 0]))
    xi = norm * np.sqrt(1.0 / (4.0 * t[..., 0] ** 2) + 1.0 / t[..., 1] ** 2)
    b2 = t[..., 2] ** 2 + t[..., 3] ** 2
    e_probe = np.sqrt(b2) / np.abs(t[..., 0])                      # each probe's e
    e = 0.5 * np.sum(e_probe * norm * np.sqrt(1.0 / t[..., 0] ** 2 + 1.0 / b2), axis=1)
    scale = np.abs(coef[:, :4]) * np.column_stack([w0[:, 0], w0[:, 1], xi[:, 0], xi[:, 1]])
    return np.column_stack([scale, e])          # e: the mean of the probes' |e_i| cond_i


def _metrics(got: np.ndarray, r: dict, rec, run_: dict) -> tuple[dict, dict]:
    """Per group: the measured errors (W, features of the group) and their bounds."""
    cfg, settle, model = run_["cfg"], run_["settle"], run_["model"]
    n, x = cfg.window, r["x"]
    c = r["coef"].shape[1]
    d = r["theta"].shape[2]
    diff = np.abs(got - x)
    kappa = float(np.max(r["cond"]))
    memory = 1.0 / (1.0 - cfg.lam)
    c_svf = 2 * (2 * cfg.svf_order + 1) * _svf_gain(cfg) if model == "ct" else 0.0
    eps_theta = kappa * U * (2 * (4 * d + 10) * memory + 2 * c_svf)
    stretch = math.sqrt(n / (n - 1))
    eps_res = stretch * (eps_theta + (d + 1) * U) + 10 * n * U
    y = np.column_stack([rec.y1, rec.y2])
    rows = [slice(settle + w * n, settle + (w + 1) * n) for w in range(WINDOWS)]
    ymax = np.array([np.abs(y[s]).max(axis=0) for s in rows])              # (W, 2)
    coef_scale = np.array([_coefficient_scale(model, r["theta"][s], r["coef"][s]).max(axis=0)
                           for s in rows])                                 # (W, C)
    res_scale = np.array([r["scale"][s].max(axis=0) for s in rows])         # (W, 2)
    kp = r["kp"]
    gaps = np.diff(np.flatnonzero(np.diff(kp["phi"]) < 0))                # samples per turn
    m_max = int(gaps.max()) + 1
    phi_max = float(np.abs(kp["phi"][settle:]).max())
    dim = 8                                       # cos, sin of ½X, 1X, 2X, 3X
    eps_b = (3 * (m_max + 8) * phi_max + 18) * U
    w_mean = (n + 1) / 2 * 3 * U
    eps_g = 2 * eps_b + 3 * w_mean + dim * (dim + 1) * U
    eps_ord = 2 * (2 * math.sqrt(dim) * (eps_b + w_mean) + dim * eps_g)
    ginv, span, xnorm = (r["fits"][..., j] for j in range(3))          # (W, 2) each
    two = 2 * c                                   # first index after the coefficients' pairs
    ns, crest = x[:, two + 16:two + 18], x[:, two + 18:two + 20]
    rms_bound, kurt_bound = _band_bounds(r, rows, n, cfg.fs)
    eps_sd = x[:, [two + 5, two + 7]]
    err = {
        "coefficients": diff[:, :two] / np.repeat(coef_scale, 2, axis=1),
        "probe mean/std": diff[:, two:two + 4] / np.repeat(ymax, 2, axis=1),
        "residual mean/std": diff[:, two + 4:two + 8] / np.repeat(res_scale, 2, axis=1),
        "order amplitudes": diff[:, two + 8:two + 16] / np.tile(ginv * (span + xnorm), 4),
        "nonsync": np.abs(got[:, two + 16:two + 18] ** 2 - ns ** 2)
        / ((1 + ginv) * (span + xnorm) ** 2),
        "crest": diff[:, two + 18:two + 20] * eps_sd / ((2 + crest) * res_scale),
        "band_rms": diff[:, two + 20:two + 22] / rms_bound,
        "kurt": diff[:, two + 22:two + 24] / kurt_bound,
    }
    bound = {"coefficients": stretch * eps_theta + 10 * n * U, "probe mean/std": 10 * n * U,
             "residual mean/std": eps_res, "order amplitudes": eps_ord,
             "nonsync": eps_ord + 3 * w_mean, "crest": eps_res, "band_rms": 1.0, "kurt": 1.0}
    return err, bound


def _band_bounds(r: dict, rows: list, n: int, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(W, 2) bounds of |d band_rms| and |d kurt| (the module docstring's "band")."""
    num, den = scipy.signal.butter(1, ref.BAND_HZ, btype="bandpass", fs=fs)
    g, a1, a2 = num[0], den[1], den[2]
    b, y = r["band"], r["y"]
    z1, z2 = b - g * y, -g * y - a2 * b
    big_m = np.max(np.abs(g * y) + np.abs(b) * (1 + abs(a1) + abs(a2)) + np.abs(z1)
                   + np.abs(z2), axis=0)
    amat, p, gain = np.array([[-a1, 1.0], [-a2, 0.0]]), np.eye(2), 0.0
    while np.abs(p).max() > 1e-20:
        gain += np.abs(p).sum(axis=1).max()
        p = amat @ p
    bmax_all = np.abs(b).max(axis=0)
    e = (2 * (6 * gain * U * big_m + 2 * U * np.max(np.abs(g * y) + np.abs(b), axis=0))
         + 16 * U * (1 + gain * (abs(a1) + abs(a2))) * bmax_all)               # (2,)
    w = (n + 1) / 2 * 3 * U + n * U
    rms_b, kurt_b = [], []
    for s in rows:
        v = b[s]
        m1, m2, m3, m4 = (np.mean(v ** j, axis=0) for j in (1, 2, 3, 4))
        bb, dd = np.abs(v).max(axis=0), np.abs(v - m1).max(axis=0)
        rms = np.sqrt(m2)
        rms_b.append((2 * bb * e + w * bb ** 2) / (2 * rms) + 4 * U * rms)
        var = m2 - m1 ** 2
        mu4 = m4 - 4 * m1 * m3 + 6 * m1 ** 2 * m2 - 3 * m1 ** 4
        grads = (np.abs(-4 * m3 + 12 * m1 * m2 - 12 * m1 ** 3) * bb
                 + np.abs(6 * m1 ** 2) * bb ** 2 + np.abs(4 * m1) * bb ** 3 + bb ** 4)
        r4 = m4 + np.abs(4 * m1 * m3) + 6 * m1 ** 2 * m2 + 3 * m1 ** 4
        d_mu4 = 8 * dd ** 3 * e + w * grads + 8 * U * r4
        d_var = 4 * dd * e + w * (bb ** 2 + 2 * np.abs(m1) * bb) + 4 * U * (m2 + m1 ** 2)
        kurt = mu4 / var ** 2
        kurt_b.append(kurt * (d_mu4 / mu4 + 2 * d_var / var) + 4 * U * kurt)
    return np.array(rms_b), np.array(kurt_b)


def test_feature_names_follow_the_documented_order(run):
    """docs/tables.md: mean/std per lane (coefficients, y1, y2, eps1, eps2), ½X..3X per probe,
    nonsync, crest, band_rms, kurt."""
    assert run["host"].x.shape[1] == len(ref.feature_names(run["model"]))
    assert run["host"].names == ref.feature_names(run["model"])


def test_host_and_firmware_match_the_reference(run):
    """Every feature of every window of every case within its derived bound, for the host
    pipeline and the float64 firmware model (both engines) alike."""
    worst: dict = {}
    bounds: dict = {}
    failures = []
    for i, (case, rec, r) in enumerate(zip(CASES, run["recs"], run["refs"])):
        assert r["kp"]["valid"][run["settle"]:].all(), f"{case}: keyphasor not valid"
        sources = {"host": run["host"].x[run["host"].recording == i],
                   **{f"fw-{e}": run["firmware"][e][i] for e in ENGINES}}
        for src, got in sources.items():
            assert got.shape == r["x"].shape, (case, src, got.shape)
            err, bound = _metrics(got, r, rec, run)
            for g, e in err.items():
                was = worst.get((src, g), (0.0, 0.0))
                worst[src, g] = (max(was[0], float(np.max(e))),
                                 max(was[1], float(np.max(e)) / bound[g]))
                bounds[g] = max(bounds.get(g, 0.0), bound[g])
                if not np.all(e <= bound[g]):
                    j = np.unravel_index(np.argmax(e), e.shape)
                    failures.append(f"{src} {case} {g}: window {j[0]} feature {j[1]} "
                                    f"error {e[j]:.3g} > bound {bound[g]:.3g}")
    for (src, g), (v, ratio) in sorted(worst.items()):
        print(f"REFPIPE {run['model']} {src:11s} {g:18s} max {v:.3g}, largest bound "
              f"{bounds[g]:.3g}, worst error / bound {ratio:.2g}")
    assert not failures, "\n".join(failures[:10])
    assert bounds["coefficients"] < 1e-3, bounds      # the bound can still see a real fault
