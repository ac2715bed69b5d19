"""Fault models: each condition as the physics it is (docs/simulator.md "Fault models").

``build_params`` turns a rig, a condition, a severity and a restart's random draws into the
parameter vector of :mod:`host.sim.rotor`, plus the bearing-defect impulse list:

* imbalance: an added mass, e_total = e_res e^{i beta_res} + s e_add e^{i beta_add} (eqs. 21-22);
* misalignment: coupling radial offset Delta = s Delta_0; preload F_p = k_c Delta in the offset
  direction, forces F_p a_n at 1X, 2X, 3X, and Hertz-contact stiffening of the bearings,
  K_b (1 + F_p / (G/2))^(1/3);
* looseness: one loosened bolt of a vertical bearing support: that bearing's clamped stiffness
  drops by 0.8^s and, once the shaft rises more than ``loose_gap_m`` above equilibrium, the
  pedestal lifts and its stiffness falls to ``loose_soft_ratio``^s of the clamped value; the
  disc sees the series combination, a bilinear spring;
* disturbance: a friction wheel driven by a second motor at ``dist_speed_ratio`` of the shaft
  speed presses on the disc rim from below: normal force N0 + k_c (penetration + wheel runout at
  the wheel's speed), Coulomb friction mu N smoothed with tanh;
* faulty bearing: an outer-race defect: impulses at BPFO (slip jitter), amplitude modulated
  by the rotating unbalance load, acting on the shaft and ringing the pedestal resonance; the
  spalled bearing is also slightly softer and more damped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import rotor as R
from .rigs import PLANT, VARIATIONS, RigSpec, effective_stiffness

__all__ = ["Draws", "NEUTRAL", "draw_restart", "build_params", "bearing_kicks",
           "static_equilibrium"]


@dataclass(frozen=True)
class Draws:
    """The per-restart random variation (paper: 'the rotor is restarted ... faults regenerated')."""

    speed: float
    stiffness: tuple[float, float]
    damping: float
    severity: float
    angle: float
    phi0: float
    phase: float
    residual_scale: float = 1.0
    residual_phase: float = 0.0


NEUTRAL = Draws(speed=1.0, stiffness=(1.0, 1.0), damping=1.0, severity=1.0, angle=0.0,
                phi0=0.0, phase=0.0)


def draw_restart(rig: RigSpec, rng: np.random.Generator, variation: str = "paper") -> Draws:
    """Draw speed, stiffness, damping and severity factors and the random angles.

    ``paper``: one-sigma normal spreads of ``rig.variation`` (the same machine restarted), the
    residual unbalance as built. ``plant``: the uniform bounds of :data:`rigs.PLANT`, and a new
    residual unbalance each restart; the fault angle keeps the paper's spread.
    """
    var = rig.variation
    if variation == "paper":
        return Draws(speed=1.0 + var["speed"] * rng.standard_normal(),
                     stiffness=tuple(1.0 + var["stiffness"] * rng.standard_normal(2)),
                     damping=1.0 + var["damping"] * rng.standard_normal(),
                     severity=1.0 + var["severity"] * rng.standard_normal(),
                     angle=var["angle"] * rng.standard_normal(),
                     phi0=rng.uniform(0.0, 2.0 * math.pi),
                     phase=rng.uniform(0.0, 2.0 * math.pi))
    if variation != "plant":
        raise ValueError(f"variation must be one of {', '.join(VARIATIONS)}, not {variation!r}")
    pl = PLANT
    return Draws(speed=1.0 + rng.uniform(-pl.speed, pl.speed),
                 stiffness=tuple(1.0 + rng.uniform(-pl.stiffness, pl.stiffness, 2)),
                 damping=1.0 + rng.uniform(-pl.damping, pl.damping),
                 severity=rng.uniform(*pl.severity),
                 angle=var["angle"] * rng.standard_normal(),
                 phi0=rng.uniform(0.0, 2.0 * math.pi),
                 phase=rng.uniform(0.0, 2.0 * math.pi),
                 residual_scale=1.0 + rng.uniform(-pl.residual, pl.residual),
                 residual_phase=rng.uniform(0.0, 2.0 * math.pi))


def _series(k_shaft: float, kb_a: float, kb_b: float) -> float:
    """Disc stiffness for a midspan disc: shaft in series with the mean of two bearings."""
    return 1.0 / (1.0 / k_shaft + 0.25 / kb_a + 0.25 / kb_b)


def build_params(rig: RigSpec, condition: str, severity: float, draws: Draws) -> np.ndarray:
    """Parameter vector for ``condition`` at ``severity`` (0 = healthy, 1 = nominal fault)."""
    if condition not in rig.conditions:
        raise ValueError(f"rig {rig.name!r} has no condition {condition!r}; "
                         f"choose from {', '.join(rig.conditions)}")
    ro, fa = rig.rotor, rig.faults
    s = severity * draws.severity
    p = np.zeros(R.N_PARAMS)
    kb = [ro.k_bearing[i] * draws.stiffness[i] for i in range(2)]
    p[[R.M, R.IP, R.G]] = ro.mass_kg, ro.ip_kgm2, ro.mass_kg * ro.gravity
    p[[R.D1, R.D2]] = np.multiply(ro.damping, draws.damping)
    p[[R.CM, R.CV, R.CQ]] = rig.motor.c_motor, rig.motor.c_viscous, rig.motor.c_quadratic
    ecc = ro.e_residual_m * draws.residual_scale * np.exp(
        1j * (ro.beta_residual_rad + draws.residual_phase))
    kb_pairs = [(kb[0], kb[0]), (kb[1], kb[1])]
    if condition == "imbalance":
        ecc += s * fa.e_added_m * np.exp(1j * (fa.beta_added_rad + draws.angle))
    elif condition == "misalignment":
        kb_pairs = _misalign(p, rig, s, draws, kb)
    elif condition == "faulty-bearing":
        soft = 1.0 - 0.1 * s
        kb_pairs = [(kb[0], kb[0] * soft), (kb[1], kb[1] * soft)]
        p[[R.D1, R.D2]] *= 1.0 + 0.2 * s
    elif condition == "looseness":
        clamp = kb[1] * 0.8**s
        kb_pairs[1] = (kb[1], clamp)
        p[R.K2SOFT] = _series(ro.k_shaft, kb[1], clamp * fa.loose_soft_ratio**s)
    elif condition == "disturbance":
        _friction_disc(p, rig, s, draws)
    p[R.K1] = _series(ro.k_shaft, *kb_pairs[0])
    p[R.K2] = _series(ro.k_shaft, *kb_pairs[1])
    p[R.ECC], p[R.BETA] = abs(ecc), np.angle(ecc)
    p[R.YREF2] = -p[R.G] / p[R.K2]
    p[R.KINK] = p[R.YREF2] + fa.loose_gap_m if condition == "looseness" else np.inf
    if rig.faults.blades:
        p[R.FBP], p[R.NBLADE] = fa.blade_force_n, fa.blades
    return p


def _misalign(p, rig, s, draws, kb):
    """Coupling offset: preload, 1X-3X forces, Hertz stiffening; returns bearing pairs."""
    fa = rig.faults
    f_pre = fa.mis_k_coupling * fa.mis_offset_m * s
    direction = 0.25 * math.pi + draws.angle
    p[R.FP1], p[R.FP2] = f_pre * math.cos(direction), f_pre * math.sin(direction)
    p[[R.MA1, R.MA2, R.MA3]] = np.multiply(fa.mis_harmonics, f_pre)
    p[R.MPSI] = draws.phase
    stiffen = (1.0 + f_pre / (0.5 * p[R.G])) ** (1.0 / 3.0)
    return [(kb[0] * stiffen, kb[0] * stiffen), (kb[1] * stiffen, kb[1] * stiffen)]


def _friction_disc(p, rig, s, draws):
    """Friction wheel on the disc rim at another speed (Bai: 'frictional disk')."""
    fa = rig.faults
    w_d = fa.dist_speed_ratio * rig.speed_rad_s * draws.speed
    p[R.N0], p[R.KC], p[R.ED] = fa.dist_normal_n * s, fa.dist_k_contact, fa.dist_runout_m
    p[R.WD], p[R.PSID], p[R.MU] = w_d, draws.phase, fa.dist_mu
    p[R.RDISC], p[R.VD], p[R.VEPS] = fa.dist_disc_radius_m, fa.dist_wheel_radius_m * w_d, 0.01


def bearing_kicks(rig: RigSpec, p: np.ndarray, severity: float, draws: Draws,
                  phi_end: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Outer-race defect impulses: shaft angles and sizes (N s) up to ``phi_end``.

    Ball passes are 2 pi / BPFO-ratio of shaft angle apart, each spacing perturbed by
    ``brg_jitter`` (slip); the size is J s (1 + q cos(angle of unbalance - load zone)), load
    zone at the bottom (-y2), so the train is amplitude modulated at 1X.
    """
    fa = rig.faults
    step = 2.0 * math.pi / rig.bpfo_ratio()
    count = int(phi_end / step * 1.1) + 2
    spacing = step * (1.0 + fa.brg_jitter * rng.standard_normal(count))
    phis = draws.phi0 + rng.uniform(0.0, step) + np.cumsum(spacing)
    phis = phis[phis < phi_end]
    load = np.cos(phis + p[R.BETA] + 0.5 * math.pi)
    sizes = fa.brg_impulse_ns * severity * draws.severity * (1.0 + fa.brg_modulation * load)
    return phis, sizes


def static_equilibrium(rig: RigSpec) -> tuple[float, float]:
    """Static sag of the healthy rig (y1, y2) in m: where the probes' zero is set."""
    k2 = effective_stiffness(rig.rotor.k_shaft, rig.rotor.k_bearing[1])
    return 0.0, -rig.rotor.mass_kg * rig.rotor.gravity / k2
