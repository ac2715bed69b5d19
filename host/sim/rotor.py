"""Jeffcott rotor dynamics (paper eqs. 17-23), integrated with fixed-step RK4.

State ``s = (y1, y2, v1, v2, phi, w)`` in SI units: y measured from the unloaded shaft axis
(so gravity G appears, eq. 22), phi the shaft angle from the keyphasor mark, w = dphi/dt.
The lateral equations (21)-(22) and the rotation equation (23) are integrated together, with
the fault forces of :mod:`host.sim.faults` added to the support force. The loop is compiled
with numba; it is sequential because looseness and rub forces depend on the state.

Parameter vector layout: the ``P_*`` indices below (one place, shared with faults.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["P_NAMES", "N_PARAMS", "ModelSetup", "integrate"]

P_NAMES = (
    "M", "K1", "K2", "D1", "D2", "G", "IP", "CM", "CV", "CQ", "ECC", "BETA",
    "KINK", "K2SOFT",                                   # looseness, vertical bilinear spring
    "FP1", "FP2", "MA1", "MA2", "MA3", "MPSI",          # misalignment preload + 1X..3X
    "N0", "KC", "ED", "WD", "PSID", "MU", "RDISC", "VD", "YREF2", "VEPS",  # friction disc
    "FBP", "NBLADE",                                    # blade pass
)
N_PARAMS = len(P_NAMES)
(M, K1, K2, D1, D2, G, IP, CM, CV, CQ, ECC, BETA, KINK, K2SOFT, FP1, FP2, MA1, MA2, MA3,
 MPSI, N0, KC, ED, WD, PSID, MU, RDISC, VD, YREF2, VEPS, FBP, NBLADE) = range(N_PARAMS)


@dataclass
class ModelSetup:
    """Everything the integrator needs for one run.

    ``p``: parameter vector; ``w_ref``, ``gate``: commanded speed (rad/s) and motor on/off per
    internal step (length n+1); ``kick_phi``, ``kick_ns``: bearing-defect impulses as shaft
    angles at which they occur and their size (N s, acting on -y2); ``s0``: initial state.
    """

    p: np.ndarray
    w_ref: np.ndarray
    gate: np.ndarray
    kick_phi: np.ndarray
    kick_ns: np.ndarray
    s0: np.ndarray
    h: float


@njit(cache=True)
def _support(s, t, p):
    """Support force on the disc (N): springs, dampers, contact, coupling; eqs. (21)-(22)."""
    y1, y2, v1, v2, phi = s[0], s[1], s[2], s[3], s[4]
    f1 = -p[K1] * y1 - p[D1] * v1
    if y2 > p[KINK]:
        f2 = -p[K2] * p[KINK] - p[K2SOFT] * (y2 - p[KINK]) - p[D2] * v2
    else:
        f2 = -p[K2] * y2 - p[D2] * v2
    f1 += p[FP1] + p[MA1] * np.cos(phi + p[MPSI]) + p[MA2] * np.cos(2 * phi + p[MPSI]) \
        + p[MA3] * np.cos(3 * phi + p[MPSI])
    f2 += p[FP2] + p[MA1] * np.sin(phi + p[MPSI]) + p[MA2] * np.sin(2 * phi + p[MPSI]) \
        + p[MA3] * np.sin(3 * phi + p[MPSI])
    f1 += p[FBP] * np.cos(p[NBLADE] * phi)
    f2 += p[FBP] * np.sin(p[NBLADE] * phi)
    return f1, f2


@njit(cache=True)
def _friction(s, t, p):
    """Friction-disc contact below the disc: normal force (up) and tangential force (N).

    The disc is pressed by N = max(0, N0 + KC (penetration change + disc runout at WD)); the
    tangential force mu N tanh(v_slip / VEPS) opposes the slip between the rims.
    """
    pen = p[YREF2] - s[1] + p[ED] * np.cos(p[WD] * t + p[PSID])
    normal = p[N0] + p[KC] * pen
    if normal <= 0.0 or p[N0] == 0.0:
        return 0.0, 0.0
    slip = p[RDISC] * s[5] + s[2] - p[VD]
    return normal, -p[MU] * normal * np.tanh(slip / p[VEPS])


@njit(cache=True)
def _deriv(s, t, w_ref, gate, p, out):
    """Right-hand side of eqs. (21)-(23) with fault forces and the motor law."""
    f1, f2 = _support(s, t, p)
    fn, ft = _friction(s, t, p)
    w = s[5]
    ce = np.cos(s[4] + p[BETA])
    se = np.sin(s[4] + p[BETA])
    torque = gate * (p[CV] * w_ref + p[CQ] * w_ref * w_ref + p[CM] * (w_ref - w)) \
        - p[CV] * w - p[CQ] * w * w + p[RDISC] * ft
    # eq. (23): support force at W acts on the arm -e(cos, sin) about the mass centre S
    phidd = (torque + p[ECC] * (f1 * se - f2 * ce)) / p[IP]
    out[0] = s[2]
    out[1] = s[3]
    out[2] = (f1 + ft) / p[M] + p[ECC] * (phidd * se + w * w * ce)
    out[3] = (f2 + fn) / p[M] - p[G] / p[M] + p[ECC] * (-phidd * ce + w * w * se)
    out[4] = w
    out[5] = phidd


@njit(cache=True)
def _rk4(s0, h, w_ref, gate, p, kick_phi, kick_ns):
    """Classical RK4 over len(w_ref)-1 steps; bearing impulses as velocity jumps."""
    n = w_ref.shape[0] - 1
    out = np.empty((n + 1, 6))
    out[0] = s0
    s = s0.copy()
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    tmp = np.empty(6)
    kick_step = np.full(kick_phi.shape[0], -1, dtype=np.int64)
    j = 0
    for i in range(n):
        t = i * h
        wm = 0.5 * (w_ref[i] + w_ref[i + 1])
        gm = 0.5 * (gate[i] + gate[i + 1])
        _deriv(s, t, w_ref[i], gate[i], p, k1)
        tmp[:] = s + 0.5 * h * k1
        _deriv(tmp, t + 0.5 * h, wm, gm, p, k2)
        tmp[:] = s + 0.5 * h * k2
        _deriv(tmp, t + 0.5 * h, wm, gm, p, k3)
        tmp[:] = s + h * k3
        _deriv(tmp, t + h, w_ref[i + 1], gate[i + 1], p, k4)
        s += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        while j < kick_phi.shape[0] and s[4] >= kick_phi[j]:
            s[3] -= kick_ns[j] / p[M]
            kick_step[j] = i + 1
            j += 1
        out[i + 1] = s
    return out, kick_step


def integrate(setup: ModelSetup) -> tuple[np.ndarray, np.ndarray]:
    """Integrate one run; returns states (n+1, 6) and the step index of each impulse.

    The step ``setup.h`` must resolve the fastest modelled dynamics (checked by the caller,
    :func:`host.sim.protocol.simulate`, at >= 20 samples per period).
    """
    if setup.p.shape != (N_PARAMS,):
        raise ValueError(f"parameter vector must have {N_PARAMS} entries")
    return _rk4(np.asarray(setup.s0, float), float(setup.h), setup.w_ref, setup.gate,
                setup.p, setup.kick_phi, setup.kick_ns)
