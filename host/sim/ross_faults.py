"""Fault and ambient forces of the ROSS physics, at the nodes of ross_rotor.POINTS (N).

Per condition (docs/simulator-ross.md "Fault forces"), severity s = severity x draws.severity:

* unbalance at the disc, U = m (e_r r_s e^{i(beta_r + psi_r)} + s e_a e^{i(beta_a + angle)}):
  F = Re/Im of U (W^2 - i W') e^{i phi};
* misalignment: ROSS's ``MisalignmentFlex`` parallel-offset reaction (hexangular flexible
  coupling, Xia et al. 2019) for offset s Delta_0 at pi/4 + angle, driven side only, at the hub;
* looseness: bearing B's vertical support clamped at K_b 0.8^s; its spring and damper both
  fall to r_soft^s of their clamped values (the support lifts off as a whole) once its
  reaction has dropped by the Jeffcott rig's fraction gap / sag;
* disturbance: a friction wheel under the disc rim (penalty contact + smoothed Coulomb);
* faulty bearing: bearing B 10 % softer, 20 % more damped, impulses at BPFO (faults.bearing_kicks);
* ambient: band-limited white force at the disc in both axes, every condition.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import signal

from . import faults
from . import ross_rotor as rr
from .rigs import RigSpec, RotorParams

__all__ = ["AMBIENT_FRAC", "AMBIENT_BAND_HZ", "MIS_TABLE", "WHEEL_V_EPS", "NL_NAMES",
           "severity_of", "unbalance", "bearing_set", "point_forces", "nonlinear_params",
           "kicks", "misalignment_table"]

AMBIENT_FRAC = 0.05         # rms per axis / residual unbalance force m e W^2
AMBIENT_BAND_HZ = 500.0     # 4th-order Butterworth low-pass of the white force
MIS_TABLE = 1024            # coupling force tabulated per revolution (periodic interpolation)
WHEEL_V_EPS = 0.01          # m/s, tanh smoothing of the Coulomb friction (as faults.py)

NL_NAMES = ("KINK", "DK", "DC", "N0", "KC", "ED", "WD", "PSID", "MU", "RDISC", "VW", "YREF", "VEPS")
(KINK, DK, DC, N0, KC, ED, WD, PSID, MU, RDISC, VW, YREF, VEPS) = range(len(NL_NAMES))
X_A, Y_A, X_D, Y_D, X_B, Y_B = 2, 3, 4, 5, 6, 7      # columns of the (n, 8) point forces


def severity_of(severity: float, draws: faults.Draws) -> float:
    """Effective severity s = severity x draws.severity (as faults.build_params)."""
    return severity * draws.severity


def unbalance(spec: RigSpec, condition: str, s: float, draws: faults.Draws) -> complex:
    """Total unbalance U (kg m) as a complex number: magnitude and angle from the mark."""
    ro, fa = spec.rotor, spec.faults
    ecc = ro.e_residual_m * draws.residual_scale * np.exp(
        1j * (ro.beta_residual_rad + draws.residual_phase))
    if condition == "imbalance":
        ecc += s * fa.e_added_m * np.exp(1j * (fa.beta_added_rad + draws.angle))
    return complex(ro.mass_kg * ecc)


def bearing_set(spec: RigSpec, condition: str, s: float, draws: faults.Draws):
    """(kb_a, kb_b, cb_a, cb_b): bearing (x, y) stiffness and damping of this run."""
    ro = spec.rotor
    kb = tuple(float(k * f) for k, f in zip(ro.k_bearing, draws.stiffness))
    cb = tuple(float(c * draws.damping) for c in rr.bearing_damping(spec.name, ro))
    kb_b, cb_b = kb, cb
    if condition == "looseness":
        kb_b = (kb[0], kb[1] * 0.8**s)
    elif condition == "faulty-bearing":
        kb_b = tuple(k * (1.0 - 0.1 * s) for k in kb)
        cb_b = tuple(c * (1.0 + 0.2 * s) for c in cb)
    return kb, kb_b, cb, cb_b


@lru_cache(maxsize=16)
def misalignment_table(name: str, ro: RotorParams, dx: float, dy: float,
                       k_coupling: float) -> np.ndarray:
    """Driven-side coupling force (x, y) over one revolution, (MIS_TABLE, 2) in N.

    ROSS's MisalignmentFlex puts +F on the driving and -F on the driven node of the coupling
    element; the motor (driving side) is ground here, so the rotor hub takes -F.
    """
    rr.import_ross()
    from ross.faults import MisalignmentFlex
    kb = tuple(ro.k_bearing)
    rotor = rr.build_rotor(name, ro, kb, kb, (0.0, 0.0), (0.0, 0.0))
    mis = MisalignmentFlex(rotor, n=0, mis_type="parallel", mis_distance_x=dx,
                           mis_distance_y=dy, mis_angle=0.0, radial_stiffness=k_coupling,
                           bending_stiffness=0.0)
    theta = np.arange(MIS_TABLE) * (2.0 * math.pi / MIS_TABLE)
    force = mis.compute_reaction_force(theta)
    out = np.stack([force[mis.dofs[6]], force[mis.dofs[7]]], axis=1)
    out.setflags(write=False)
    return out


def _ambient(spec: RigSpec, n: int, h: float, u_abs_res: float, speed: float,
             rng: np.random.Generator) -> np.ndarray:
    """White Gaussian force low-passed at AMBIENT_BAND_HZ, rms AMBIENT_FRAC m e W^2 (n, 2)."""
    sos = signal.butter(4, AMBIENT_BAND_HZ, fs=1.0 / h, output="sos")
    impulse = signal.sosfilt(sos, np.r_[1.0, np.zeros(int(20.0 / (AMBIENT_BAND_HZ * h)))])
    gain = math.sqrt(float(np.sum(impulse**2)))
    rms = AMBIENT_FRAC * u_abs_res * speed**2
    return signal.sosfilt(sos, rng.standard_normal((n, 2)), axis=0) * (rms / gain)


def point_forces(spec: RigSpec, condition: str, s: float, draws: faults.Draws,
                 phi: np.ndarray, w_ref: np.ndarray, h: float,
                 rng: np.random.Generator) -> np.ndarray:
    """Forces that do not depend on the state, (n, 8) at POINTS (x, y each), on the grid."""
    fa = spec.faults
    out = np.zeros((len(phi), 8))
    u = unbalance(spec, condition, s, draws)
    wdot = np.gradient(w_ref, h)
    rot = u * (w_ref**2 - 1j * wdot) * np.exp(1j * phi)
    out[:, X_D], out[:, Y_D] = rot.real, rot.imag
    if condition == "misalignment" and s > 0:
        psi = 0.25 * math.pi + draws.angle
        delta = s * fa.mis_offset_m
        table = misalignment_table(spec.name, spec.rotor, delta * math.cos(psi),
                                   delta * math.sin(psi), fa.mis_k_coupling)
        grid = np.arange(MIS_TABLE + 1) * (2.0 * math.pi / MIS_TABLE)
        wrapped = np.mod(phi, 2.0 * math.pi)
        for col, axis in ((0, 0), (1, 1)):
            out[:, col] = np.interp(wrapped, grid, np.r_[table[:, axis], table[0, axis]])
    if fa.blades:
        blade = fa.blade_force_n * np.exp(1j * fa.blades * phi)
        out[:, X_D] += blade.real
        out[:, Y_D] += blade.imag
    u_res = spec.rotor.mass_kg * spec.rotor.e_residual_m
    out[:, X_D:Y_D + 1] += _ambient(spec, len(phi), h, u_res, float(np.mean(w_ref)), rng)
    return out


def nonlinear_params(spec: RigSpec, condition: str, s: float, draws: faults.Draws,
                     model: rr.ModalModel, kb_b_y: float, cb_b_y: float) -> np.ndarray:
    """Parameters of the state-dependent forces (NL_NAMES) for ross_rk.integrate."""
    fa = spec.faults
    p = np.zeros(len(NL_NAMES))
    p[KINK] = np.inf
    p[VEPS] = WHEEL_V_EPS
    q_eq = model.static(np.zeros(8))
    y_eq = model.b @ q_eq
    if condition == "looseness":
        p[KINK] = y_eq[Y_B] * (1.0 + fa.loose_gap_m / faults.static_equilibrium(spec)[1])
        p[DK] = kb_b_y * (1.0 - fa.loose_soft_ratio**s)
        p[DC] = cb_b_y * (1.0 - fa.loose_soft_ratio**s)
    elif condition == "disturbance":
        w_d = fa.dist_speed_ratio * spec.speed_rad_s * draws.speed
        p[[N0, KC, ED]] = fa.dist_normal_n * s, fa.dist_k_contact, fa.dist_runout_m
        p[[WD, PSID, MU]] = w_d, draws.phase, fa.dist_mu
        p[[RDISC, VW, YREF]] = fa.dist_disc_radius_m, fa.dist_wheel_radius_m * w_d, y_eq[Y_D]
    return p


def kicks(spec: RigSpec, condition: str, severity: float, draws: faults.Draws,
          phi: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Outer-race impulses on bearing B: grid step of each and its size (N s, on -y)."""
    if condition != "faulty-bearing":
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    p = faults.build_params(spec, condition, severity, draws)
    kick_phi, kick_ns = faults.bearing_kicks(spec, p, severity, draws, float(phi[-1]), rng)
    return np.searchsorted(phi, kick_phi).astype(np.int64), kick_ns
