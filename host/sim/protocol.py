"""Simulate recordings: one condition, or the paper's whole protocol with restarts.

The paper (section III.A) records each condition for 12 s to train, then restarts the rotor five
times and regenerates the faults for recall. Here restart 0 is the training run and restarts
1..N the recall runs; every restart draws its own variation (:func:`faults.draw_restart`),
impulse train and noise from ``np.random.SeedSequence([seed, rig, condition, restart])``, so the
same arguments give the same file bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..recording import Recording, write_recording
from . import faults, rotor, sensors
from .rigs import PHYSICS, PROFILES, RIGS, VARIATIONS, RigSpec, get_rig

__all__ = ["PHYSICS", "SpeedProfile", "simulate", "simulate_protocol", "protocol_runs",
           "speed_command"]


@dataclass(frozen=True)
class SpeedProfile:
    """Commanded speed: ``constant`` (with slight wander), ``ramp`` up from ``start_frac`` of
    the nominal speed over ``ramp_s`` seconds, or ``coast`` (motor off at t = 0)."""

    kind: str = "constant"
    start_frac: float = 0.4
    ramp_s: float = 10.0
    wander: bool = True

    def __post_init__(self):
        if self.kind not in PROFILES:
            raise ValueError(f"speed profile must be one of {', '.join(PROFILES)}")


def speed_command(rig: RigSpec, profile: SpeedProfile, t: np.ndarray, speed_factor: float,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Commanded speed (rad/s) and motor gate on the internal grid; t = 0 starts recording.

    Wander: three slow sines (0.05-0.5 Hz, random phases) of total size ``wander_frac``.
    """
    w_nom = rig.speed_rad_s * speed_factor
    w = np.full_like(t, w_nom)
    gate = np.ones_like(t)
    if profile.kind == "ramp":
        frac = np.clip(t / profile.ramp_s, 0.0, 1.0)
        w *= profile.start_frac + (1.0 - profile.start_frac) * frac
    elif profile.kind == "coast":
        gate[t > 0] = 0.0
    freqs = rng.uniform(0.05, 0.5, 3)
    phases = rng.uniform(0.0, 2.0 * math.pi, 3)
    if profile.wander:
        amp = rig.motor.wander_frac / math.sqrt(1.5)
        w *= 1.0 + amp * np.sin(2 * math.pi * freqs[:, None] * t + phases[:, None]).sum(0)
    return w, gate


def _fastest_hz(rig: RigSpec, p: np.ndarray) -> float:
    """Highest frequency the ODE itself must resolve (forcing and modes)."""
    f_rot = rig.speed_rad_s / (2 * math.pi)
    modes = math.sqrt(max(p[rotor.K1], p[rotor.K2]) / p[rotor.M]) / (2 * math.pi)
    return max(modes, 3.0 * f_rot, p[rotor.NBLADE] * f_rot, p[rotor.WD] / (2 * math.pi))


def simulate(rig: str | RigSpec, condition: str, *, seconds: float = 12.0, seed: int = 0,
             restart: int = 0, severity: float = 1.0, fs: float = 200.0,
             profile: SpeedProfile = SpeedProfile(), variation: str = "paper",
             physics: str = "jeffcott") -> Recording:
    """Simulate one recording of ``rig`` in ``condition`` (eqs. 17-23 plus fault forces).

    Returns a :class:`host.recording.Recording` at ``fs`` Hz, ``seconds`` long, after a
    settling time ``rig.settle_s`` that is simulated and discarded. ``variation``: ``paper``
    (the same machine restarted) or ``plant`` (rigs.PlantVariation); ``physics``: one of
    :data:`PHYSICS`.
    """
    spec = get_rig(rig) if isinstance(rig, str) else rig
    if variation not in VARIATIONS:
        raise ValueError(f"variation must be one of {', '.join(VARIATIONS)}, not {variation!r}")
    if physics not in PHYSICS:
        raise ValueError(f"physics must be one of {', '.join(PHYSICS)}, not {physics!r}")
    if physics == "ross" and profile.kind != "constant":
        raise ValueError(f"--physics ross simulates constant speed only, not the "
                         f"{profile.kind} profile")
    rig_index = list(RIGS).index(spec.name) if spec.name in RIGS else 99
    ss = np.random.SeedSequence([seed, rig_index, _cond_index(spec, condition), restart])
    rng_draw, rng_kick, rng_sense = (np.random.default_rng(s) for s in ss.spawn(3))
    draws = faults.draw_restart(spec, rng_draw, variation)
    install = sensors.draw_installation(seed, rig_index, variation)
    rate = spec.internal_rate_hz if physics == "jeffcott" else _ross().INTERNAL_RATE_HZ
    decim = max(1, round(rate / fs))
    h = 1.0 / (fs * decim)
    n_settle = round(spec.settle_s * fs) * decim
    n_rec = round(seconds * fs)
    t = (np.arange(n_settle + n_rec * decim + 1) - n_settle) * h
    w_ref, gate = speed_command(spec, profile, t, draws.speed, rng_draw)
    if physics == "jeffcott":
        rel_um, phi = _jeffcott_motion(spec, condition, severity, draws, t, h, w_ref, gate,
                                       rng_kick)
    else:
        rel_um, phi = _ross().motion(spec, condition, severity, draws, t, w_ref, rng_kick)
    meta = _metadata(spec, condition, severity, seed, restart, profile, h, variation, physics,
                     install)
    return _measure(spec, rel_um, phi, h, decim, n_settle, n_rec, rng_sense, install, meta)


def _ross():
    """host.sim.ross_physics, loaded on first use (it imports ROSS lazily itself)."""
    from . import ross_physics
    return ross_physics


def _jeffcott_motion(spec, condition, severity, draws, t, h, w_ref, gate, rng_kick):
    """Displacement at the probes (um from the healthy sag, pedestal ringing included) and
    shaft angle on the internal grid t: eqs. (21)-(23) with the fault forces, RK4."""
    p = faults.build_params(spec, condition, severity, draws)
    if 1.0 / h < 20.0 * _fastest_hz(spec, p):
        raise ValueError(f"internal rate {1 / h:g} Hz is below 20x the fastest dynamics")
    kick_phi, kick_ns = _kicks(spec, condition, p, severity, draws, t, w_ref, rng_kick)
    s0 = np.array([p[rotor.FP1] / p[rotor.K1], (p[rotor.FP2] + p[rotor.N0] - p[rotor.G])
                   / p[rotor.K2], 0.0, 0.0, draws.phi0, w_ref[0]])
    setup = rotor.ModelSetup(p=p, w_ref=w_ref, gate=gate, kick_phi=kick_phi,
                             kick_ns=kick_ns, s0=s0, h=h)
    states, kick_step = rotor.integrate(setup)
    rel = (states[:, :2] - np.array(faults.static_equilibrium(spec))) * 1e6
    fa = spec.faults
    rel[:, 1] -= sensors.housing_response(kick_step, kick_ns, rel.shape[0], h,
                                          fa.brg_housing_hz, fa.brg_housing_zeta,
                                          fa.brg_housing_um_per_ns)
    return rel, states[:, 4]


def _cond_index(spec: RigSpec, condition: str) -> int:
    if condition not in spec.conditions:
        raise ValueError(f"rig {spec.name!r} has no condition {condition!r}; "
                         f"choose from {', '.join(spec.conditions)}")
    return spec.conditions.index(condition)


def _kicks(spec, condition, p, severity, draws, t, w_ref, rng):
    if condition != "faulty-bearing":
        return np.zeros(0), np.zeros(0)
    phi_end = draws.phi0 + 1.05 * np.sum(w_ref) * (t[1] - t[0])
    return faults.bearing_kicks(spec, p, severity, draws, phi_end, rng)


def _measure(spec, rel_um, phi, h, decim, n_settle, n_rec, rng, install, meta):
    """Probes, AA filter, sampling, ADC and keyphasor for the motion on the internal grid."""
    sampled = sensors.aa_decimate(rel_um[:-1], decim, 1.0 / h)
    first = n_settle // decim
    sampled = sampled[first:first + n_rec]
    y_um = sensors.add_runout_and_noise(sampled, phi[n_settle:n_settle + n_rec * decim:decim],
                                        spec.probe, rng)
    y_um, clipped = sensors.adc_convert(y_um, spec.probe, spec.adc, install)
    t_kp = sensors.keyphasor_times(phi, h, spec.probe.kp_mark_rad,
                                   spec.probe.kp_jitter_s, rng) - n_settle * h
    fs = 1.0 / (h * decim)
    t_kp = t_kp[(t_kp > -1.0 / fs) & (t_kp <= (n_rec - 1) / fs)]
    meta.update(adc_clipped_y1=int(clipped[0]), adc_clipped_y2=int(clipped[1]))
    return Recording(t0=0.0, fs=fs, y1=y_um[:, 0], y2=y_um[:, 1], keyphasor=t_kp,
                     metadata=meta)


def _metadata(spec, condition, severity, seed, restart, profile, h, variation, physics,
              install):
    pr, adc = spec.probe, spec.adc
    source = ("rotorfdi host.sim (Jeffcott rotor, Bai et al. 2000 eqs. 17-23)"
              if physics == "jeffcott" else "rotorfdi host.sim (ROSS finite-element rotor)")
    meta = {"source": source, "physics": physics, "variation": variation,
            "rig": spec.name, "condition": condition, "severity": f"{severity:g}",
            "seed": str(seed), "restart": str(restart),
            "speed_rpm": f"{spec.motor.speed_rpm:g}", "speed_profile": profile.kind,
            "channels": "y1=horizontal probe, y2=vertical probe, kp=photo-switch keyphasor",
            "internal_rate_hz": f"{1.0 / h:g}",
            "aa_filter": "linear-phase Kaiser FIR, pass 0.4 fs, >=60 dB from 0.5 fs, "
                         "delay compensated",
            "probe_sensitivity_v_per_mm": f"{pr.sensitivity_v_per_mm:g}",
            "probe_gap_v": f"{pr.gap_v:g}", "probe_noise_um_rms": f"{pr.noise_um_rms:g}",
            "adc_bits": str(adc.bits), "adc_full_scale_v": f"{adc.full_scale_v:g}",
            "keyphasor_mark_rad": f"{pr.kp_mark_rad:g}"}
    if install is not sensors.AS_BUILT:       # the truth of this installation, for analysis
        meta["installed_probe_gap_um"] = " ".join(f"{g:.1f}" for g in install.gap_um)
        meta["installed_sensitivity_factor"] = " ".join(f"{f:.4f}" for f in install.sensitivity)
    return meta


def protocol_runs(rig: str | RigSpec, restarts: int) -> list[tuple[str, int]]:
    """(condition, restart) pairs of the protocol: every condition, restarts 0..N."""
    spec = get_rig(rig) if isinstance(rig, str) else rig
    return [(c, r) for c in spec.conditions for r in range(restarts + 1)]


def simulate_protocol(rig: str | RigSpec, out_dir: str | Path, *, restarts: int = 5,
                      seconds: float = 12.0, seed: int = 0, fs: float = 200.0,
                      progress=None, variation: str = "paper",
                      physics: str = "jeffcott") -> list[Path]:
    """Write one file per condition and restart, ``<rig>_<condition>_r<k>.csv``.

    ``progress``, if given, wraps the run list (e.g. ``tqdm``); ``variation`` and ``physics``
    as :func:`simulate`.
    """
    spec = get_rig(rig) if isinstance(rig, str) else rig
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = protocol_runs(spec, restarts)
    paths = []
    for condition, restart in (progress(runs) if progress else runs):
        rec = simulate(spec, condition, seconds=seconds, seed=seed, restart=restart, fs=fs,
                       variation=variation, physics=physics)
        paths.append(write_recording(rec, out / f"{spec.name}_{condition}_r{restart}.csv"))
    return paths
