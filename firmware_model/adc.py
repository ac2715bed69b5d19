"""The card's analog input for the two eddy-current probes: volts -> ADC codes -> micrometres.

Probe and card (the simulator's sensor chain, host.sim.sensors, with the same defaults):

    V     = V_gap + S y               probe output, S in V/um (sensitivity V/mm / 1000)
    V_in  = V - V_offset              the card removes its nominal gap voltage V_offset
    code  = clip(round(V_in / lsb), -2**(b-1), 2**(b-1) - 1),   lsb = 2 FS / 2**b

Codes outside the range are clipped and counted per stream and channel (never silent).  The
firmware reads the code (LDI from IOSTRB), converts it (FLOAT) and scales it to micrometres
with one table constant (MPYF), assuming the nominal gap: y = code * (lsb / S).  A probe whose
gap voltage differs from the card's offset therefore reads with a DC bias, as on the bench.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["AdcConfig", "AdcReading", "card_for", "adc_codes", "scale_codes"]


@dataclass(frozen=True)
class AdcConfig:
    """ADC ``bits``, range +-``full_scale_v``, probe sensitivity (V/mm), gap and card offset (V).

    ``offset_v`` None means the card's offset equals the probe's gap voltage.
    """

    bits: int = 12
    full_scale_v: float = 10.0
    sensitivity_v_per_mm: float = 7.87
    gap_v: float = -9.0
    offset_v: float | None = None

    def __post_init__(self) -> None:
        bits = self.bits
        if isinstance(bits, bool) or not isinstance(bits, int) or not 2 <= bits <= 24:
            raise ValueError(f"ADC bits must be an integer 2..24, got {self.bits!r}")
        if not (np.isfinite(self.full_scale_v) and self.full_scale_v > 0):
            raise ValueError(f"full_scale_v must be positive, got {self.full_scale_v!r}")
        if not (np.isfinite(self.sensitivity_v_per_mm) and self.sensitivity_v_per_mm != 0):
            raise ValueError("sensitivity_v_per_mm must be finite and nonzero")

    @property
    def lsb_v(self) -> float:
        """Volts per code."""
        return 2.0 * self.full_scale_v / 2 ** self.bits

    @property
    def um_per_code(self) -> float:
        """The firmware's scale constant: micrometres per code at the nominal gap."""
        return self.lsb_v / (self.sensitivity_v_per_mm * 1e-3)

    @property
    def full_scale_um(self) -> float:
        """The displacement that reads the full scale, um."""
        return self.full_scale_v / (self.sensitivity_v_per_mm * 1e-3)

    @property
    def code_range(self) -> tuple[int, int]:
        """Lowest and highest code."""
        return -(2 ** (self.bits - 1)), 2 ** (self.bits - 1) - 1


def card_for(adc: AdcConfig, range_um: float) -> AdcConfig:
    """The card with its input range set to a sensor: +-``full_scale_v`` reads +-``range_um``
    (the gain between probe and converter; the tables' FdiConfig.adc_range_um); 0 leaves the
    card as it is."""
    if not range_um:
        return adc
    return replace(adc, sensitivity_v_per_mm=adc.full_scale_v / (range_um * 1e-3))


@dataclass(frozen=True)
class AdcReading:
    """Codes (int64, the input's shape) and clipped samples per stream (axis 0 is time)."""

    codes: np.ndarray
    clipped: np.ndarray


def adc_codes(y_um, cfg: AdcConfig) -> AdcReading:
    """Convert displacements (um, time on axis 0) to codes, counting clipped samples.

    Parameters
    ----------
    y_um : array_like
        Probe displacement, micrometres.
    cfg : AdcConfig
        Probe and converter.
    """
    y = np.asarray(y_um, dtype=np.float64)
    if not np.all(np.isfinite(y)):
        raise ValueError("probe signal holds a non-finite sample")
    offset = cfg.gap_v if cfg.offset_v is None else cfg.offset_v
    v_in = cfg.gap_v + cfg.sensitivity_v_per_mm * 1e-3 * y - offset
    code = np.round(v_in / cfg.lsb_v)
    lo, hi = cfg.code_range
    clipped = ((code < lo) | (code > hi)).sum(axis=0)
    return AdcReading(np.clip(code, lo, hi).astype(np.int64), np.asarray(clipped, dtype=np.int64))


def scale_codes(codes, cfg: AdcConfig, *, ar):
    """The firmware's scaling of codes to micrometre words: STF(FLOAT(code) * um_per_code).

    Parameters
    ----------
    codes : int or int array
        One sample's codes (a batch of streams).
    cfg : AdcConfig
        Gives the scale constant.
    ar : Arith
        The firmware's number format (counts FLOAT, LDF, MPYF, STF).
    """
    return ar.store(ar.mul(ar.float_(codes), ar.const(cfg.um_per_code)))
