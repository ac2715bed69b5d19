"""Rig parameters: the rotor kit and the centrifugal fan, in one documented place.

Every number the simulator uses for a rig lives here, in SI units, with the closed-form
Jeffcott quantities (paper eqs. 19-20, 28-29) computed from them. The values are plausible for
the rigs of Bai et al. (2000), section III, sized as docs/simulator.md "Rigs" states (shaft
sizing, checked against ROSS) with the fault magnitudes of its "Fault models".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "RotorParams", "MotorParams", "ProbeParams", "AdcParams", "FaultParams", "RigSpec",
    "RIGS", "CONDITIONS", "PROFILES", "PHYSICS", "VARIATIONS", "PlantVariation", "PLANT", "get_rig",
    "effective_stiffness", "natural_frequency", "damping_ratio", "unbalance_response",
]

CONDITIONS = ("normal", "disturbance", "imbalance", "misalignment", "looseness",
              "faulty-bearing")
PROFILES = ("constant", "ramp", "coast")
"""Speed profiles the motor can follow (host.sim.protocol.SpeedProfile)."""
PHYSICS = ("jeffcott", "ross")
"""The rotor models: the Jeffcott rotor of host.sim.rotor (eqs. 17-23) or a ROSS finite-element
rotor (host.sim.ross_physics, the ``ross`` extra)."""
VARIATIONS = ("paper", "plant")
"""How recordings differ: ``paper`` the same machine restarted (``RigSpec.variation``),
``plant`` machines as a plant has them (:class:`PlantVariation`)."""


def _shaft_stiffness(e_pa: float, d_m: float, span_m: float) -> float:
    """Midspan stiffness 48EI/L^3 of a simply supported round shaft."""
    return 48.0 * e_pa * (math.pi * d_m**4 / 64.0) / span_m**3


@dataclass(frozen=True)
class RotorParams:
    """Jeffcott rotor with flexible bearings (paper Fig. 3, eqs. 17-23).

    ``k_shaft`` is K, ``k_bearing`` the per-bearing stiffness (K1 horizontal, K2 vertical),
    ``damping`` (d1, d2) acts at the disc; ``e_residual_m`` is the residual eccentricity e at
    angle ``beta_residual_rad`` from the keyphasor mark.
    """

    mass_kg: float
    k_shaft: float
    k_bearing: tuple[float, float]
    damping: tuple[float, float]
    ip_kgm2: float
    e_residual_m: float
    beta_residual_rad: float
    shaft_d_m: float
    span_m: float
    e_modulus_pa: float = 211e9
    gravity: float = 9.81


@dataclass(frozen=True)
class MotorParams:
    """Induction motor linearised about its operating point, and the load torque.

    T_motor = T_load(W) + c_motor (W - w) with W the commanded speed; T_load = c_v w + c_q w^2.
    """

    speed_rpm: float
    c_motor: float
    c_viscous: float
    c_quadratic: float
    wander_frac: float = 1e-3


@dataclass(frozen=True)
class ProbeParams:
    """Eddy-current probes y1 (horizontal), y2 (vertical), runout and noise; photo switch."""

    sensitivity_v_per_mm: float = 7.87
    gap_v: float = -9.0
    noise_um_rms: float = 0.3
    runout_um: tuple[float, float, float] = (0.8, 0.4, 0.2)
    runout_phase_rad: tuple[float, float, float] = (0.6, 2.1, -1.3)
    kp_mark_rad: float = 0.0
    kp_jitter_s: float = 2e-6


@dataclass(frozen=True)
class AdcParams:
    """DSP-card ADC after gap removal: ``bits`` (0 = no quantisation), range +-``full_scale_v``."""

    bits: int = 12
    full_scale_v: float = 10.0


@dataclass(frozen=True)
class FaultParams:
    """Fault model parameters at severity 1 (docs/simulator.md "Fault models")."""

    e_added_m: float
    beta_added_rad: float
    mis_offset_m: float
    mis_k_coupling: float
    mis_harmonics: tuple[float, float, float]
    loose_gap_m: float
    loose_soft_ratio: float
    dist_speed_ratio: float
    dist_normal_n: float
    dist_k_contact: float
    dist_runout_m: float
    dist_mu: float
    brg_balls: int
    brg_d_over_D: float
    brg_impulse_ns: float
    brg_modulation: float
    brg_jitter: float
    brg_housing_hz: float
    brg_housing_zeta: float
    brg_housing_um_per_ns: float
    blades: int = 0
    blade_force_n: float = 0.0
    dist_disc_radius_m: float = 0.0375
    dist_wheel_radius_m: float = 0.02


@dataclass(frozen=True)
class RigSpec:
    """A whole rig: rotor, motor, sensors, faults, the conditions it offers, rates."""

    name: str
    rotor: RotorParams
    motor: MotorParams
    probe: ProbeParams
    adc: AdcParams
    faults: FaultParams
    conditions: tuple[str, ...]
    internal_rate_hz: float = 10_000.0
    settle_s: float = 1.5
    variation: dict = field(default_factory=lambda: {"speed": 0.003, "stiffness": 0.01,
                                                     "damping": 0.03, "severity": 0.05,
                                                     "angle": 0.1})

    @property
    def speed_rad_s(self) -> float:
        """Nominal shaft speed in rad/s."""
        return self.motor.speed_rpm * 2.0 * math.pi / 60.0

    def bpfo_ratio(self) -> float:
        """Outer-race ball-pass frequency per shaft revolution, (n/2)(1 - d/D)."""
        return 0.5 * self.faults.brg_balls * (1.0 - self.faults.brg_d_over_D)


@dataclass(frozen=True)
class PlantVariation:
    """``--variation plant``: the spread between machines and installations of one rig design.

    Per recording: fault severity U(``severity``). Per restart: residual unbalance
    x U(1 -+ ``residual``) at a uniformly random phase; speed, support stiffness (each
    direction) and damping x U(1 -+ the fraction). Per seed (one installation, kept over its
    restarts and conditions): probe sensitivity x U(1 -+ ``sensitivity``) and a DC gap of
    U(``gap_um``) per probe, which the probe reports with the vibration. All bounds are uniform.
    """

    severity: tuple[float, float] = (0.5, 1.0)
    residual: float = 0.30
    speed: float = 0.02
    stiffness: float = 0.05
    damping: float = 0.10
    sensitivity: float = 0.03
    gap_um: tuple[float, float] = (200.0, 1000.0)


PLANT = PlantVariation()


def effective_stiffness(k_shaft: float, k_bearing: float) -> float:
    """K' = K / (1 + K / (2 K_b)), paper eqs. (19)-(20)."""
    return k_shaft / (1.0 + k_shaft / (2.0 * k_bearing))


def natural_frequency(rotor: RotorParams, axis: int) -> float:
    """Undamped natural frequency w0 = sqrt(K'/M) in rad/s, eq. (28); axis 0 or 1."""
    return math.sqrt(effective_stiffness(rotor.k_shaft, rotor.k_bearing[axis]) / rotor.mass_kg)


def damping_ratio(rotor: RotorParams, axis: int) -> float:
    """xi = d / (2 sqrt(K' M)), eq. (29) with the errata correction (docs/errata.md)."""
    k_eff = effective_stiffness(rotor.k_shaft, rotor.k_bearing[axis])
    return rotor.damping[axis] / (2.0 * math.sqrt(k_eff * rotor.mass_kg))


def unbalance_response(rotor: RotorParams, axis: int, omega: float,
                       ecc_m: float) -> tuple[float, float]:
    """Steady 1X amplitude (m) and phase lag (rad) of eqs. (24)-(25) at constant speed.

    |Y| = e r^2 / sqrt((1 - r^2)^2 + (2 xi r)^2), lag = atan2(2 xi r, 1 - r^2).
    """
    r = omega / natural_frequency(rotor, axis)
    xi = damping_ratio(rotor, axis)
    amp = ecc_m * r * r / math.hypot(1.0 - r * r, 2.0 * xi * r)
    return amp, math.atan2(2.0 * xi * r, 1.0 - r * r)


_KIT_SHAFT = _shaft_stiffness(211e9, 0.010, 0.5)
_FAN_SHAFT = _shaft_stiffness(211e9, 0.025, 0.6)

ROTOR_KIT = RigSpec(
    name="rotor-kit",
    rotor=RotorParams(mass_kg=0.8, k_shaft=_KIT_SHAFT, k_bearing=(1.5e5, 3.0e5),
                      damping=(6.8, 6.8), ip_kgm2=1.0e-3, e_residual_m=10e-6,
                      beta_residual_rad=0.4, shaft_d_m=0.010, span_m=0.5),
    motor=MotorParams(speed_rpm=1500.0, c_motor=0.025, c_viscous=2e-4, c_quadratic=0.0),
    probe=ProbeParams(),
    adc=AdcParams(),
    faults=FaultParams(
        e_added_m=40e-6, beta_added_rad=2.0,
        mis_offset_m=0.3e-3, mis_k_coupling=4.0e3, mis_harmonics=(0.15, 0.35, 0.05),
        loose_gap_m=1e-6, loose_soft_ratio=0.0015,
        dist_speed_ratio=0.6, dist_normal_n=1.0, dist_k_contact=5.0e3, dist_runout_m=100e-6,
        dist_mu=0.3,
        brg_balls=8, brg_d_over_D=6.75 / 28.5, brg_impulse_ns=6e-4, brg_modulation=0.5,
        brg_jitter=0.015, brg_housing_hz=620.0, brg_housing_zeta=0.05,
        brg_housing_um_per_ns=2.0e3),
    conditions=CONDITIONS,
)

FAN = RigSpec(
    name="fan",
    rotor=RotorParams(mass_kg=9.0, k_shaft=_FAN_SHAFT, k_bearing=(3.0e6, 6.0e6),
                      damping=(108.0, 108.0), ip_kgm2=0.0675, e_residual_m=12e-6,
                      beta_residual_rad=-0.9, shaft_d_m=0.025, span_m=0.6),
    motor=MotorParams(speed_rpm=1750.0, c_motor=1.44, c_viscous=0.0, c_quadratic=2.4e-4),
    probe=ProbeParams(runout_um=(1.0, 0.5, 0.3), runout_phase_rad=(-0.4, 1.2, 2.5)),
    adc=AdcParams(),
    faults=FaultParams(
        e_added_m=35e-6, beta_added_rad=-2.4,
        mis_offset_m=0.4e-3, mis_k_coupling=4.0e4, mis_harmonics=(0.15, 0.35, 0.05),
        loose_gap_m=1e-6, loose_soft_ratio=0.0015,
        dist_speed_ratio=0.6, dist_normal_n=0.0, dist_k_contact=0.0, dist_runout_m=0.0,
        dist_mu=0.0,
        brg_balls=9, brg_d_over_D=7.94 / 39.04, brg_impulse_ns=1.2e-2, brg_modulation=0.5,
        brg_jitter=0.015, brg_housing_hz=480.0, brg_housing_zeta=0.05,
        brg_housing_um_per_ns=3.0e2,
        blades=12, blade_force_n=2.0),
    conditions=tuple(c for c in CONDITIONS if c != "disturbance"),
)

RIGS = {ROTOR_KIT.name: ROTOR_KIT, FAN.name: FAN}


def get_rig(name: str) -> RigSpec:
    """Return the rig named ``rotor-kit`` or ``fan``; ValueError otherwise."""
    try:
        return RIGS[name]
    except KeyError:
        raise ValueError(f"unknown rig {name!r}; choose from {', '.join(RIGS)}") from None
