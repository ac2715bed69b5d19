"""Bit-accuracy of every kernel per number format against the float64 run of the same kernel.

Same inputs (quantized to the target's words by ``ar.encode``, as the firmware would see them),
batches of independent streams (one interface call per op for the whole batch).  Each test
prints ``BITACC <kernel> <format> max=... rms=... bound=... regression=...`` and asserts both
bounds (the derived one, and 10x the error measured on the same case: MEASURED below);
docs/bit_accuracy.md records them.

Units of one operation (``U``):
  ieee32  round to nearest: memory/coefficient/op u = 2**-24 relative.
  c3x     coefficient and input words by TI's RND rule: 2**-24; register ops (ADDF/MPYF into the
          40-bit register, 32-bit mantissa, truncating): 2**-31; STF truncates to 24 bits: 2**-23.
  fixed   Qm.n: every rounding <= 1 LSB = 2**-n absolute (covers floor/half-up/half-even).

SVF bound (first-order running error of x[k+1] = Ad x[k] + Bd u[k]).  The computed state obeys
x^[k+1] = Ad x^[k] + Bd u[k] + delta[k] with, row-wise,
    |delta[k]| <= eps_rel * (|Ad| |x^[k]| + |Bd| |u[k]|) + u_store |x^[k+1]|,
eps_rel = u_coef + u_in + (n + 1) u_op (coefficient, input and the n+1 MPYF/ADDF roundings of a
row).  The error e = x^ - x obeys e[k+1] = Ad e[k] + delta[k], so
    max_k |e[k]|_inf <= G max_k |delta[k]|_inf,   G = sum_{j>=0} |Ad^j|_inf,
evaluated on the float64 trajectory.
Fixed point: |delta| <= 2**-n ((n + 2) + (|Ad||x| + |Bd||u|)/2).

RLS bound (first-order perturbation of the least-squares problem the recursion solves,
min sum lam^(K-k) (y - psi^T theta)^2 + lam^K |theta|^2/p0, normal matrix R_K).  Each sample
perturbs psi, y and P by at most c_rls u relative, c_rls = 4 d + 8 (the d MACs of h and of the
den, the h spill, recip's 5 u, the update's 3 roundings); a relative perturbation eps of the
normal equations moves theta by <= kappa_2(R_K) eps (Higham, "Accuracy and Stability", sec. 20.1),
so |dtheta|_inf / |theta|_inf <= kappa_2(R_K) c_rls u.  The UD form (Bierman) perturbs each
factor entry instead: f_j = (U^T psi)_j takes <= d MACs and a spill (2d + 1 u), alpha_j <= d MACs
(2d u), D_j' = D_j alpha_(j-1) r_j / lam recip's 5 u and 3 roundings, the store 1 u: c_ud = 4 d
+ 10 per sample, the same order as the conventional form (it is backward stable, Bierman 1977,
and stays positive definite by construction).  Plus the stored theta itself: each STF
adds <= u_store |theta| (one-sided on c3x), and the recursion e_k = (I - g_k psi_k^T) e_(k-1) +
delta_k forgets an error only at the gain's rate, 1/k for lam = 1 (then e_K <= (K+1)/2 u_store,
as for a running mean) or 1 - lam: + min((K+1)/2, 1/(1-lam)) u_store.

Chain bound: the SVF bound above, relative to each regressor's range (eps_svf), enters the RLS
as a regressor perturbation: |dtheta| / |theta| <= kappa_2(R_K) (c_rls u + eps_svf) + the
theta-store term.
"""

import numpy as np
import pytest

from dsp import chain, rls, svf, window_stats
from dsp.formats import make_arith

FLOAT_UNITS = {  # u_coef/u_in, u_op, u_store
    "ieee32": (2.0 ** -24, 2.0 ** -24, 2.0 ** -24),
    "c3x": (2.0 ** -24, 2.0 ** -31, 2.0 ** -23),
}


def _fixed_formats():
    try:
        make_arith("q8.24")
    except (ImportError, ModuleNotFoundError):
        return []
    return ["q8.24"]


FORMATS = sorted(FLOAT_UNITS) + _fixed_formats()


# Regression bounds, beside the derived ones.  The derived bounds hold by numerical analysis but
# sit 7-17000x above what these cases measure, so a small regression passes them; each case is
# also held to REGRESSION x its measured max error (the max over the streams, states and steps of
# that exact case; `pytest -s`, BITACC lines).  All measured 2026-12-17.  Where 10x the
# measurement exceeds the derived bound (ct_recover xi, ieee32) the derived bound is the binding
# one.  When a kernel's arithmetic changes on purpose: re-measure, update this table and
# docs/bit_accuracy.md.
REGRESSION = 10
MEASURED = {
    ("svf[2000Hz,200Hz]", "c3x"): 3.787e-07,
    ("svf[2000Hz,200Hz]", "ieee32"): 3.047e-07,
    ("svf[2000Hz,200Hz]", "q8.24"): 6.389e-07,
    ("svf[200Hz,30Hz]", "c3x"): 2.791e-07,
    ("svf[200Hz,30Hz]", "ieee32"): 2.259e-07,
    ("svf[200Hz,30Hz]", "q8.24"): 5.092e-07,
    ("rls[conventional, lam=1]", "c3x"): 4.656e-07,
    ("rls[conventional, lam=1]", "ieee32"): 4.656e-07,
    ("rls[conventional, lam=1]", "q8.24"): 3.149e-07,
    ("rls[conventional, lam=0.99]", "c3x"): 3.749e-07,
    ("rls[conventional, lam=0.99]", "ieee32"): 3.141e-07,
    ("rls[conventional, lam=0.99]", "q8.24"): 1.914e-07,
    ("rls[ud, lam=1]", "c3x"): 4.540e-07,
    ("rls[ud, lam=1]", "ieee32"): 4.656e-07,
    ("rls[ud, lam=1]", "q8.24"): 3.130e-07,
    ("rls[ud, lam=0.99]", "c3x"): 3.141e-07,
    ("rls[ud, lam=0.99]", "ieee32"): 3.939e-07,
    ("rls[ud, lam=0.99]", "q8.24"): 1.895e-07,
    ("window_mean", "c3x"): 1.071e-06,
    ("window_mean", "ieee32"): 1.071e-06,
    ("window_mean", "q8.24"): 3.109e-07,
    ("window_std(rel)", "c3x"): 4.246e-07,
    ("window_std(rel)", "ieee32"): 3.112e-07,
    ("window_std(rel)", "q8.24"): 2.196e-07,
    ("ct_chain_theta[probe1]", "c3x"): 8.659e-07,
    ("ct_chain_theta[probe1]", "ieee32"): 2.073e-07,
    ("ct_chain_theta[probe1]", "q8.24"): 4.535e-06,
    ("ct_chain_theta[probe2]", "c3x"): 7.986e-07,
    ("ct_chain_theta[probe2]", "ieee32"): 4.924e-07,
    ("ct_chain_theta[probe2]", "q8.24"): 6.589e-06,
    **{(f"ct_recover[probe{p}].{name}", fmt): v for p in (1, 2) for (name, fmt), v in {
        ("omega0", "c3x"): 1.703e-08, ("xi", "c3x"): 1.155e-07, ("e", "c3x"): 2.980e-07,
        ("omega0", "ieee32"): 1.703e-08, ("xi", "ieee32"): 1.155e-07, ("e", "ieee32"): 5.960e-08,
        ("omega0", "q8.24"): 6.812e-08, ("xi", "q8.24"): 2.027e-06, ("e", "q8.24"): 3.338e-06,
    }.items()},                                         # the two probes measure the same
}


def _check(kernel, fmt, err, bound):
    """Print the BITACC line, assert the derived bound and the regression bound."""
    err = np.asarray(err, dtype=np.float64)
    mx, rms = float(np.max(np.abs(err))), float(np.sqrt(np.mean(err ** 2)))
    regression = REGRESSION * MEASURED[(kernel, fmt)]
    print(f"\nBITACC {kernel} {fmt} max={mx:.3e} rms={rms:.3e} bound={bound:.3e} "
          f"regression={regression:.3e}")
    assert mx <= bound, f"{kernel} {fmt}: error {mx:.3e} above the derived bound {bound:.3e}"
    assert mx <= regression, (f"{kernel} {fmt}: error {mx:.3e} above the regression bound "
                              f"{regression:.3e} ({REGRESSION}x the measured)")


def _frac_bits(fmt):
    return int(fmt.split(".")[1])


def _svf_bound(fmt, design, x, traj):
    a, b = np.abs(design.a_d), np.abs(design.b_d)
    drive = np.einsum("ij,kj...->ki...", a, np.abs(traj)) + np.einsum("i,k...->ki...", b,
                                                                      np.abs(x))
    g, p = 0.0, np.eye(design.order)
    for _ in range(20000):
        g += np.max(np.sum(np.abs(p), axis=1))
        p = design.a_d @ p
        if np.max(np.abs(p)) < 1e-18:
            break
    if fmt in FLOAT_UNITS:
        u_c, u_op, u_st = FLOAT_UNITS[fmt]
        delta = (2 * u_c + (design.order + 1) * u_op) * drive + u_st * np.abs(traj)
    else:
        delta = 2.0 ** -_frac_bits(fmt) * ((design.order + 2) + 0.5 * drive)
    return g * float(np.max(delta))


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("fs, cutoff_hz", [(2000.0, 200.0), (200.0, 30.0)])
def test_svf_format_vs_float64_within_running_error_bound(fmt, fs, cutoff_hz):
    rng = np.random.default_rng(21)
    x = rng.uniform(-1.0, 1.0, (300, 32))
    design = svf.svf_design(order=4, cutoff=2 * np.pi * cutoff_hz, fs=fs)
    ref_ar, ar = make_arith("float64"), make_arith(fmt)
    want = svf.svf_run(x, svf.svf_coeffs(design, ar=ref_ar), ar=ref_ar)
    got = svf.svf_run(x, svf.svf_coeffs(design, ar=ar), ar=ar)
    bound = _svf_bound(fmt, design, x, want)
    _check(f"svf[{fs:g}Hz,{cutoff_hz:g}Hz]", fmt, got - want, bound)
    assert not ar.events


def _rls_data(rng, k=300, d=4, batch=16):
    psi = rng.uniform(-0.5, 0.5, (k, d, batch))
    theta = np.array([0.5, -1.0, 0.25, 1.5])[:d]
    y = np.einsum("kdb,d->kb", psi, theta) + 0.01 * rng.standard_normal((k, batch))
    return psi, y


def _normal_matrix(psi, lam, p0):
    k, d, _ = psi.shape
    w = lam ** (k - 1 - np.arange(k))
    return np.einsum("k,kib,kjb->bij", w, psi, psi) + lam ** k / p0 * np.eye(d)


def _kappa(psi, lam, p0):
    return float(np.max(np.linalg.cond(_normal_matrix(psi, lam, p0))))


def _rls_units(fmt, psi, lam, p0, theta):
    """(u for P/h/g, u for the theta store), relative.  Fixed point: 1 LSB = 2**-n absolute,
    relative to the smallest entry scale of P, 1/lambda_max(R_K), and to max|theta|."""
    if fmt in FLOAT_UNITS:
        return FLOAT_UNITS[fmt][2], FLOAT_UNITS[fmt][2]
    lsb = 2.0 ** -_frac_bits(fmt)
    lam_max = float(np.max(np.linalg.eigvalsh(_normal_matrix(psi, lam, p0))))
    return lsb * max(1.0, lam_max), lsb / float(np.min(np.max(np.abs(theta), axis=0)))


def _memory(k, lam):
    return (k + 1) / 2 if lam == 1.0 else min((k + 1) / 2, 1 / (1 - lam))


def _unit(fmt):
    if fmt in FLOAT_UNITS:
        return FLOAT_UNITS[fmt][2]
    return 2.0 ** -_frac_bits(fmt)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("lam", [1.0, 0.99])
@pytest.mark.parametrize("form", rls.FORMS)
def test_rls_format_vs_float64_within_perturbation_bound(fmt, lam, form):
    psi, y = _rls_data(np.random.default_rng(8))
    p0, d = 10.0, psi.shape[1]
    _, want = rls.rls_run(psi, y, lam=lam, p0=p0, ar=make_arith("float64"))
    ar = make_arith(fmt)
    state, got = rls.rls_run(psi, y, lam=lam, p0=p0, ar=ar, form=form)
    rel = np.abs(got[-1] - want[-1]) / np.max(np.abs(want[-1]), axis=0)
    u, u_th = _rls_units(fmt, psi, lam, p0, want[-1])
    c_rls = 4 * d + (8 if form == "conventional" else 10)
    bound = _kappa(psi, lam, p0) * c_rls * u + _memory(len(y), lam) * u_th
    _check(f"rls[{form}, lam={lam:g}]", fmt, rel, bound)
    assert not np.any(state.diverged)


@pytest.mark.parametrize("fmt", FORMATS)
def test_window_stats_format_vs_float64_within_welford_bound(fmt):
    """mean: e_k = (1 - 1/k) e_(k-1) + delta_k gives e_N <= (N + 1)/2 * 3u max|x| (3 roundings
    per update); std: Chan-Golub-LeVeque, relative <= 4 N u (1 + |mean|/sigma).  Fixed point:
    u = 1 LSB absolute; here max|x| >= 1 and sigma ~ 1, so the same forms bound it."""
    rng = np.random.default_rng(9)
    n = 128
    x = 2.0 + rng.standard_normal((n * 2, 16))
    m, s = window_stats.window_run(x, n_window=n, ar=make_arith(fmt))
    mr, sr = window_stats.window_reference(x, n_window=n)
    u = _unit(fmt)
    bound_m = (n + 1) / 2 * 3 * u * np.max(np.abs(x))
    bound_s = 4 * n * u * (1 + np.max(np.abs(mr) / sr))
    _check("window_mean", fmt, m - mr, bound_m)
    _check("window_std(rel)", fmt, s / sr - 1, bound_s)


def _runup_snippet():
    from test_rotor_models import jeffcott_runup
    rec = jeffcott_runup(fs=200.0, seconds=20.0)
    return {k: v[-300:] for k, v in rec.items()}        # 18.5-20 s: approaching resonance


@pytest.mark.parametrize("fmt", FORMATS)
def test_ct_chain_format_vs_float64_theta_within_bound(fmt):
    rec = _runup_snippet()
    cfg = chain.CtConfig(fs=200.0, cutoff=2 * np.pi * 30, p0=10.0, speed_unit=2 * np.pi * 100)
    _, want = chain.ct_run(rec, cfg, ar=make_arith("float64"))
    ar = make_arith(fmt)
    _, got = chain.ct_run(rec, cfg, ar=ar)
    np.testing.assert_allclose(want, chain.ct_reference(rec, cfg), rtol=1e-9, atol=1e-12)
    for probe, (psi, eps_svf) in enumerate(_ct_psi(rec, cfg, fmt)):
        rel = np.abs(got[-1, probe] - want[-1, probe]) / np.max(np.abs(want[-1, probe]))
        u, u_th = _rls_units(fmt, psi[..., None], cfg.lam, cfg.p0, want[-1, probe][:, None])
        bound = (_kappa(psi[..., None], cfg.lam, cfg.p0) * ((4 * 4 + 8) * u + eps_svf)
                 + _memory(len(rec["y1"]), cfg.lam) * u_th)
        _check(f"ct_chain_theta[probe{probe + 1}]", fmt, rel, bound)
    print(f"ops per sample ({fmt}): {sum(ar.counts.values()) / len(rec['y1']):.0f}")


def _ct_psi(rec, cfg, fmt):
    """Per probe: regressors (float64 reference SVF) and the SVF bound relative to their range.

    The forcing regressors are computed in the target too (sin/cos within 47u absolute,
    dsp.formats.elementary, times |u| <= max|u|), which adds 47u + 4u to their SVF input error.
    """
    design = svf.svf_design(order=cfg.order, cutoff=cfg.cutoff, fs=cfg.fs)
    w, a = rec["dphi"] / cfg.cutoff, rec["ddphi"] / cfg.cutoff ** 2
    s, c = np.sin(rec["phi"]), np.cos(rec["phi"])
    forcing = [a * s + w * w * c, a * c - w * w * s]
    fu = [svf.svf_reference(f, design) for f in forcing]
    eps_f = max(_svf_bound(fmt, design, f, t) / np.max(np.abs(t)) for f, t in zip(forcing, fu))
    eps_f += 51 * _unit(fmt) * max(np.max(np.abs(f)) / np.max(np.abs(t[:, 0]))
                                       for f, t in zip(forcing, fu))
    out = []
    for key in ("y1", "y2"):
        fy = svf.svf_reference(rec[key], design)
        eps_y = _svf_bound(fmt, design, rec[key], fy) / np.min(np.max(np.abs(fy), axis=0))
        psi = np.stack([fy[:, 2], fy[:, 1], fu[0][:, 0], fu[1][:, 0]], axis=1)
        out.append((psi, max(eps_y, eps_f)))
    return out


def _one_call(kernel, ar):
    if kernel == "svf":
        co = svf.svf_coeffs(svf.svf_design(), ar=ar)
        svf.svf_step(svf.svf_init(co, ar=ar), ar.const(0.5), co, ar=ar)
    elif kernel == "rls":
        st = rls.rls_init(4, p0=10.0, ar=ar)
        rls.rls_step(st, [ar.encode(0.5)] * 4, ar.encode(1.0), lam=0.99, ar=ar)
    elif kernel == "window":
        st = window_stats.window_init(n_window=4, ar=ar)
        window_stats.window_step(st, ar.encode(0.5), ar=ar)
    else:
        st = chain.ct_init(chain.CtConfig(), ar=ar)
        ar.reset_counts()
        chain.ct_step(st, {k: ar.encode(0.5) for k in ("y1", "y2", "phi", "dphi", "ddphi")},
                      ar=ar)


@pytest.mark.parametrize("kernel", ["svf", "rls", "window", "ct_step"])
def test_cycle_mix_per_call_is_priced_and_same_for_c3x_and_ieee32(kernel):
    """The counting path reports the instruction mix of one call and firmware_model prices it
    (on-chip operands); the two float cores execute the same kernel program, so the mixes agree
    outside the format-specific elementary hooks."""
    from firmware_model.cycles import cycles_of
    mixes = {}
    for fmt in ("ieee32", "c3x"):
        ar = make_arith(fmt)
        _one_call(kernel, ar)
        mixes[fmt] = dict(ar.counts)
        print(f"\nCYCLEMIX {kernel} {fmt} cycles={cycles_of(mixes[fmt])} "
              f"{sorted(mixes[fmt].items())}")
    core = ("MPYF", "ADDF", "SUBF", "STF")
    assert all(mixes["ieee32"].get(m) == mixes["c3x"].get(m) for m in core)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("probe", [1, 2])
def test_ct_recover_format_vs_float64_within_elementary_bounds(fmt, probe):
    """w0 = ws rsqrt(A1): encode u + rsqrt 6u + MPYF 2u -> 9u; xi = -A2 r / 2: + NEGF, 2 MPYF
    -> 13u; e = sqrt(b1^2 + b2^2) r^2: encode 2u + MAC 4u + sqrt 8u + r^2 (2 x 6u + 2u) + MPYF
    2u -> 30u (relative; dsp.formats.elementary's bounds).  Fixed point: the same counts of 1-LSB
    roundings, relative to the smallest intermediate (A2 ~ 0.034 at ws = 2 pi 30); omega0 is
    returned in units of 2 pi 100 rad/s so that Q8.24 holds it."""
    from test_rotor_models import PHI0, W0, XI, E

    from dsp import rotor_models as rm
    ws = 2 * np.pi * 30
    theta = rm.ct_theta(probe=probe, omega0=W0, xi=XI, e=E, phi0=PHI0, omega_s=ws)
    ar, unit = make_arith(fmt), 2 * np.pi * 100
    got = rm.ct_recover([ar.encode(v) for v in theta], probe=probe, omega_s=ws, ar=ar,
                        omega_unit=unit)
    u = _unit(fmt) if fmt in FLOAT_UNITS else _unit(fmt) / min(abs(theta[1]), 1 / 4.1)
    for name, want, units in (("omega0", W0 / unit, 9), ("xi", XI, 13), ("e", E, 30)):
        rel = ar.decode(got[name]) / want - 1
        _check(f"ct_recover[probe{probe}].{name}", fmt, rel, units * u)
