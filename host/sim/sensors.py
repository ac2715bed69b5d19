"""Sensors of the rigs: anti-alias filter and sampling, eddy-current probes, ADC, keyphasor.

Signal chain per probe (docs/design.md "Files users hold", docs/simulator.md "Sensors"):
shaft displacement relative to the probe mount (internal rate) -> anti-alias FIR, sampled at
the acquisition rate -> + mechanical/electrical runout (a function of shaft angle) + electrical
noise -> probe volts V = V_gap + S y -> gap removal and ADC (bits, range, clipping counted) ->
back to micrometres with the nominal sensitivity. The photo switch gives one pulse per
revolution when the shaft angle passes the mark, with a small timing jitter.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal

from .rigs import PLANT, AdcParams, ProbeParams


@dataclass(frozen=True)
class Installation:
    """One machine's probes as mounted: sensitivity factor and DC gap (um) per probe (y1, y2).

    The card converts with the nominal sensitivity and removes the nominal gap voltage, so a
    probe reports ``sensitivity * (y + gap_um)``: its gap as a DC level, scaled like the
    vibration.
    """

    sensitivity: tuple[float, float] = (1.0, 1.0)
    gap_um: tuple[float, float] = (0.0, 0.0)


AS_BUILT = Installation()
"""``--variation paper``: probes at the nominal sensitivity, zeroed at the healthy sag."""


def draw_installation(seed: int, rig_index: int, variation: str) -> Installation:
    """The installation of seed ``seed``: :data:`AS_BUILT` for ``paper``; for ``plant`` drawn
    from ``SeedSequence([seed, rig_index, 'install'])``, the same for every condition and
    restart of the seed (rigs.PlantVariation)."""
    if variation == "paper":
        return AS_BUILT
    rng = np.random.default_rng(np.random.SeedSequence([seed, rig_index, 0x1A57]))
    sens = 1.0 + rng.uniform(-PLANT.sensitivity, PLANT.sensitivity, 2)
    gap = rng.uniform(*PLANT.gap_um, 2)
    return Installation(sensitivity=tuple(sens.tolist()), gap_um=tuple(gap.tolist()))

__all__ = ["aa_decimate", "aa_filter_taps", "add_runout_and_noise", "adc_convert",
           "keyphasor_times", "housing_response", "Installation", "AS_BUILT", "draw_installation"]

AA_PASS_FRAC = 0.4      # pass band edge, fraction of the output rate (80 Hz at 200 Hz)
AA_STOP_FRAC = 0.5      # stop band edge: the output Nyquist frequency
AA_ATTEN_DB = 60.0


@lru_cache(maxsize=8)
def aa_filter_taps(fs_in: float, decim: int) -> np.ndarray:
    """Linear-phase Kaiser FIR: pass 0.4 fs_out, >= 60 dB from fs_out/2, odd length."""
    fs_out = fs_in / decim
    width = (AA_STOP_FRAC - AA_PASS_FRAC) * fs_out / (0.5 * fs_in)
    numtaps, beta = signal.kaiserord(AA_ATTEN_DB, width)
    numtaps += 1 - numtaps % 2
    cutoff = 0.5 * (AA_PASS_FRAC + AA_STOP_FRAC) * fs_out
    taps = signal.firwin(numtaps, cutoff, window=("kaiser", beta), fs=fs_in)
    taps.setflags(write=False)
    return taps


def aa_decimate(x: np.ndarray, decim: int, fs_in: float) -> np.ndarray:
    """Anti-alias filter and keep every ``decim``-th sample (output j = input j*decim).

    The filter is zero-phase (a linear-phase FIR with its delay compensated), as a
    delta-sigma acquisition front end with delay-corrected time stamps.
    """
    taps = np.array(aa_filter_taps(float(fs_in), int(decim)))
    return signal.resample_poly(x, 1, decim, axis=0, window=taps)


def housing_response(kick_steps: np.ndarray, kick_ns: np.ndarray, n: int, h: float,
                     freq_hz: float, zeta: float, um_per_ns: float) -> np.ndarray:
    """Bearing-pedestal resonance rung by defect impulses, exact impulse invariance (um).

    Each impulse J_k at step n_k adds um_per_ns J_k r^m sin(m theta) at step n_k + m, with
    r = exp(-zeta w T), theta = w sqrt(1 - zeta^2) T.
    """
    drive = np.zeros(n)
    ok = (kick_steps >= 0) & (kick_steps < n)
    np.add.at(drive, kick_steps[ok], um_per_ns * kick_ns[ok])
    w = 2.0 * np.pi * freq_hz
    r = np.exp(-zeta * w * h)
    theta = w * np.sqrt(1.0 - zeta * zeta) * h
    return signal.lfilter([0.0, r * np.sin(theta)], [1.0, -2.0 * r * np.cos(theta), r * r],
                          drive)


def add_runout_and_noise(y_um: np.ndarray, phi: np.ndarray, probe: ProbeParams,
                         rng: np.random.Generator) -> np.ndarray:
    """Add shaft runout (1X-3X of the shaft angle, probe y2 sees it 90 deg later) and noise."""
    out = np.array(y_um, dtype=float)
    for axis, offset in ((0, 0.0), (1, -0.5 * np.pi)):
        for order, (amp, ph) in enumerate(zip(probe.runout_um, probe.runout_phase_rad), 1):
            out[:, axis] += amp * np.cos(order * (phi + offset) + ph)
    out += rng.normal(0.0, probe.noise_um_rms, size=out.shape)
    return out


def adc_convert(y_um: np.ndarray, probe: ProbeParams, adc: AdcParams,
                install: Installation = AS_BUILT) -> tuple[np.ndarray, np.ndarray]:
    """Probe volts, gap removal, ADC; returns (micrometres, clipped count per channel).

    V = V_gap + S f (y + g) with S in V/um, f and g the installation's sensitivity factor and
    gap; the card subtracts the nominal gap voltage, converts +-full_scale_v with ``bits`` bits
    (round to nearest, saturate) and divides by the nominal S. ``bits == 0`` skips the ADC.
    """
    s_v_per_um = probe.sensitivity_v_per_mm * 1e-3
    # exact for AS_BUILT: x * 1.0 and x + 0.0 are exact, so paper recordings keep their bytes
    volts = probe.gap_v + s_v_per_um * np.asarray(install.sensitivity) * (
        y_um + np.asarray(install.gap_um))
    v_in = volts - probe.gap_v
    if adc.bits == 0:
        return v_in / s_v_per_um, np.zeros(y_um.shape[1], dtype=np.int64)
    lsb = 2.0 * adc.full_scale_v / 2**adc.bits
    code = np.round(v_in / lsb)
    lo, hi = -(2 ** (adc.bits - 1)), 2 ** (adc.bits - 1) - 1
    clipped = ((code < lo) | (code > hi)).sum(axis=0)
    return np.clip(code, lo, hi) * lsb / s_v_per_um, clipped


def keyphasor_times(phi: np.ndarray, h: float, mark: float, jitter_s: float,
                    rng: np.random.Generator) -> np.ndarray:
    """Times (s, from the first internal sample) when phi passes mark + 2 pi k, plus jitter.

    phi is the integrated shaft angle on the internal grid (step h, non-decreasing); each
    crossing is located by linear interpolation between the two bracketing steps.
    """
    turns = (phi - mark) / (2.0 * np.pi)
    first, last = np.ceil(turns[0]), np.floor(turns[-1])
    if last < first:
        return np.zeros(0)
    targets = np.arange(first, last + 1.0)
    i = np.clip(np.searchsorted(turns, targets, side="left"), 1, len(turns) - 1)
    frac = (targets - turns[i - 1]) / (turns[i] - turns[i - 1])
    times = (i - 1 + frac) * h
    return times + rng.normal(0.0, jitter_s, size=times.shape)
