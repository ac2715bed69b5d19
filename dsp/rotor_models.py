"""Rotor models: continuous Jeffcott (case 1, eqs. 24-38) and discrete ARX(2) (case 2, eqs. 45-47).

Case 1 (continuous time).  Eqs. (26)-(27) with the keyphasor angle phi and speed phi', phi'':

    u_c = phi'' sin(phi) + phi'^2 cos(phi),    u_s = phi'' cos(phi) - phi'^2 sin(phi)
    y_i = -a_1i y_i'' - a_2i y_i' + (forcing),   a_1i = 1/w0i^2, a_2i = 2 xi_i / w0i   (35)

In the SVF's normalised time tau = ws t (ws = SVF cutoff; dsp.svf) the regressors are the SVF
states of y_i (y~' = y'/ws, y~'' = y''/ws^2) and the SVF-filtered u~ = u / ws^2, so every
regressor is O(1).  Both probes use the same data vector layout
``psi_i = [y~_i'', y~_i', u~_c, u~_s]`` and regressand ``y~_i`` (the filtered y_i), with

    probe 1: theta_1 = [-A1, -A2, e cos(phi0) A1, e sin(phi0) A1]      (eqs. 31, 33)
    probe 2: theta_2 = [-A1, -A2, e sin(phi0) A1, -e cos(phi0) A1]     (eqs. 32, 34, reordered)

where A1 = (ws/w0)^2, A2 = 2 xi ws/w0.  Recovery (eqs. 36-38 corrected, docs/errata.md):
w0 = ws / sqrt(A1), xi = A2 / (2 sqrt(A1)), e = sqrt(b1^2 + b2^2) / A1 (in y's unit).

Case 2 (discrete time, eqs. 45-47), two regressor layouts (``forcing_lags``):

    without lags (default):  psi_i(k) = [y_i(k-1), y_i(k-2), f1(k), f2(k)],
                             theta_i = [-a_1i, -a_2i, b_1i, b_2i]                       (d = 4)
    eq. (45) as printed:     psi_i(k) = [y_i(k-1), y_i(k-2), f1(k), f1(k-1), f2(k), f2(k-1)],
                             theta_i = [-a_1i, -a_2i, b_1i, b_2i, b_3i, b_4i]           (d = 6)

with the forcing either the paper's literal ``f1 = w' cos(phi)``, ``f2 = w' sin(phi)`` (eq. 45;
vanishes at constant speed) or the unbalance force ``f1 = w^2 cos(phi)``, ``f2 = w^2 sin(phi)``;
both scaled by 1/w_ref^2.  The AR part maps to continuous poles by s = ln(z) / T (host side:
needs ln and atan2).

Why two layouts (docs/errata.md, eq. 45): at constant speed w, f1(k-1) = cos(wT) f1(k) +
sin(wT) f2(k) and f2(k-1) = cos(wT) f2(k) - sin(wT) f1(k), so the printed layout's four forcing
regressors span two dimensions: two parameters are not identified, the RLS covariance winds up
along them (lam < 1), their estimates random-walk and amplify rounding.  Without the lags the
model is identifiable at constant speed (b_1i, b_2i represent the lag terms' 1X contribution
exactly), but the lag terms' coefficients depend on the speed, so over a run-up (lam = 1) only
the printed layout identifies the poles properly.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CT_DIM", "dt_dim", "DT_FORCING", "ct_forcing", "ct_recover", "ct_phase", "ct_theta",
    "dt_forcing", "ar_poles_to_continuous", "dt_theta_ar",
]

CT_DIM = 4


def dt_dim(forcing_lags: bool) -> int:
    """Parameters per probe of the DT model: 6 with eq. (45)'s forcing lags, else 4."""
    return 6 if forcing_lags else 4
DT_FORCING = ("literal", "unbalance")


def ct_forcing(phi, dphi, ddphi, *, omega_s: float, ar, speed_unit: float = 1.0, sc=None):
    """Normalised forcing regressors (u~_c, u~_s) of eqs. (26)-(27) in registers.

    Parameters
    ----------
    phi, dphi, ddphi : register values
        Keyphasor angle (rad, reduced modulo 2 pi), speed in units of ``speed_unit`` rad/s,
        acceleration in units of ``speed_unit**2`` rad/s^2.
    omega_s : float
        The time scale (the SVF cutoff, rad/s).
    ar : Arith
        The number format.
    speed_unit : float
        rad/s per input unit (1 for float formats; e.g. 2 pi 100 so a Q8.24 word holds it).
    sc : tuple, optional
        (sin phi, cos phi) registers already computed (dsp.chain shares them with the orders).

    Notes
    -----
    Registers: phi, w^2, a, then sin/cos (their own temporaries); 5 MPYF, 1 ADDF, 1 SUBF,
    2 constant loads plus the sin and cos routines.  No spills.
    """
    w = ar.mul(dphi, ar.const(speed_unit / omega_s))
    a = ar.mul(ddphi, ar.const((speed_unit / omega_s) ** 2))
    w2 = ar.mul(w, w)
    s, c = sc if sc is not None else (ar.sin(phi), ar.cos(phi))
    u_c = ar.add(ar.mul(a, s), ar.mul(w2, c))
    u_s = ar.sub(ar.mul(a, c), ar.mul(w2, s))
    return u_c, u_s


def ct_theta(*, probe: int, omega0: float, xi: float, e: float, phi0: float,
             omega_s: float) -> np.ndarray:
    """The true theta of ``probe`` for a Jeffcott rotor (omega0, xi, e, phi0) at time scale
    ``omega_s``: the inverse of :func:`ct_recover` (float64)."""
    _check_probe(probe)
    a1, a2 = (omega_s / omega0) ** 2, 2.0 * xi * omega_s / omega0
    b_cos, b_sin = e * np.cos(phi0) * a1, e * np.sin(phi0) * a1
    forcing = [b_cos, b_sin] if probe == 1 else [b_sin, -b_cos]
    return np.array([-a1, -a2] + forcing)


def ct_recover(theta: list, *, probe: int, omega_s: float, ar, omega_unit: float = 1.0) -> dict:
    """Process coefficients from theta_i (eqs. 36-38, corrected): w0, xi, e as words.

    Parameters
    ----------
    theta : list of 4 words
        theta_i as stored by the RLS.
    probe : {1, 2}
        Which probe's layout theta follows.
    omega_s : float
        The SVF time scale (rad/s).
    ar : Arith
        The number format.
    omega_unit : float
        rad/s per unit of the returned omega0 word (1 for float formats; e.g. 2 pi 100 so a
        Q8.24 word holds it).

    Returns
    -------
    dict with 'omega0' (in ``omega_unit``), 'xi', 'e' (words in ``ar``'s format); phi0 is
    :func:`ct_phase` (host side).

    Notes
    -----
    A1 is taken as |theta[0]| so the routine stays in the domain of rsqrt before the estimate
    has converged.  Schedule: 8 registers suffice (A1, r = rsqrt(A1), A2, b1, b2, temporaries).
    """
    _check_probe(probe)
    if len(theta) != CT_DIM:
        raise ValueError(f"theta must hold {CT_DIM} words, got {len(theta)}")
    a1 = ar.abs(ar.load(theta[0]))
    r = ar.rsqrt(a1)
    omega0 = ar.mul(r, ar.const(omega_s / omega_unit))
    xi = ar.mul(ar.mul(ar.neg(ar.load(theta[1])), r), ar.const(0.5))
    b1, b2 = ar.load(theta[2]), ar.load(theta[3])
    e = ar.mul(ar.sqrt(ar.mac(ar.mul(b1, b1), b2, b2)), ar.mul(r, r))
    return {"omega0": ar.store(omega0), "xi": ar.store(xi), "e": ar.store(e)}


def ct_phase(theta: list, *, probe: int, ar) -> np.ndarray:
    """The unbalance angle phi0 (rad, float64) from theta_i's forcing words (eqs. 31-34): host
    side, the firmware has no atan2 and does not need it."""
    _check_probe(probe)
    t2, t3 = ar.decode(theta[2]), ar.decode(theta[3])
    return np.arctan2(t3, t2) if probe == 1 else np.arctan2(t2, -t3)


def dt_forcing(phi, dphi, ddphi, *, forcing: str, omega_ref: float, ar,
               speed_unit: float = 1.0, sc=None):
    """(f1(k), f2(k)) of eq. (45) in registers, scaled by 1/omega_ref^2.

    ``forcing='literal'``: (w' cos phi, w' sin phi) as the paper prints it;
    ``forcing='unbalance'``: (w^2 cos phi, w^2 sin phi), the unbalance force of eqs. (21)-(22).
    phi, dphi, ddphi, ar, speed_unit, sc as for :func:`ct_forcing`.
    """
    if forcing not in DT_FORCING:
        raise ValueError(f"forcing must be one of {DT_FORCING}, got {forcing!r}")
    if forcing == "literal":
        amp = ar.mul(ddphi, ar.const((speed_unit / omega_ref) ** 2))
    else:
        w = ar.mul(dphi, ar.const(speed_unit / omega_ref))
        amp = ar.mul(w, w)
    s, c = sc if sc is not None else (ar.sin(phi), ar.cos(phi))
    return ar.mul(amp, c), ar.mul(amp, s)


def dt_theta_ar(*, omega0: float, xi: float, fs: float) -> np.ndarray:
    """True AR part [-a1, -a2] of the 2nd-order system (omega0, xi) sampled at fs (z = e^{sT})."""
    s = -xi * omega0 + 1j * omega0 * np.sqrt(1.0 - xi ** 2)
    z = np.exp(s / fs)
    return np.array([2.0 * z.real, -abs(z) ** 2])


def ar_poles_to_continuous(theta_ar, *, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """w0 and xi from the AR part ``theta_ar`` (theta[0] = -a1, theta[1] = -a2): s = ln(z) fs.

    Works elementwise on arrays of estimates.  Real pole pairs give the geometric mean
    frequency and xi >= 1 (as the continuous pair would).
    """
    t0, t1 = np.asarray(theta_ar[0], dtype=np.float64), np.asarray(theta_ar[1], dtype=np.float64)
    disc = np.sqrt((t0 ** 2 + 4.0 * t1).astype(np.complex128))   # z^2 - t0 z - t1 = 0
    s1, s2 = np.log(0.5 * (t0 + disc)) * fs, np.log(0.5 * (t0 - disc)) * fs
    omega0 = np.sqrt(np.abs(s1 * s2))
    xi = -0.5 * (s1 + s2).real / omega0
    return omega0, xi


def _check_probe(probe) -> None:
    if probe not in (1, 2):
        raise ValueError(f"probe must be 1 or 2, got {probe!r}")
