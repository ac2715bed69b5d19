"""The card's acquisition seen from training: an ADC range that follows the sensor, and the
probes the firmware would read flat.

The firmware reads each probe through a 12-bit converter (firmware_model.adc): the card's own
range, +-10 V at 7.87 V/mm, is +-1270.6 um, 0.62 um per step -- an eddy-current probe's.  A
displacement integrated from an accelerometer (CWRU, MaFaulDa) moves a few micrometres and is
a step or two of that.  So the tables carry the range the network was trained at
(FdiConfig.adc_range_um, the card's input gain set to the sensor; firmware_model.adc.card_for)
and recall reads through the same.  :func:`choose_range` picks it:

1. ``--adc-full-scale-um`` when given;
2. else the sensor chain the recordings name (``adc_full_scale_v`` / ``probe_sensitivity_v_per_mm``
   in their metadata, as the simulator writes; the card's own when it equals it), when every
   training recording names the same one;
3. else from the training signals: the smallest 1-2-5 value at least :data:`HEADROOM` times the
   largest |y1|, |y2| of any training recording (6 dB of headroom for a larger fault at recall).

:func:`flat_probes` applies the firmware's flat rule (firmware_model.undecided: window std below
one ADC step) to the training windows, which were computed through that same ADC
(host.features.extract): a probe flat at recall is flat here, and training refuses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_model.adc import AdcConfig, card_for
from firmware_model.tables import FdiConfig
from firmware_model.undecided import flat_features, flat_threshold_um

__all__ = ["HEADROOM", "AdcRange", "choose_range", "FlatProbe", "flat_probes"]

HEADROOM = 2.0
"""Range over the training recordings' peak when the range is chosen from the signals."""


@dataclass(frozen=True)
class AdcRange:
    """The probes' range at the ADC's full scale (um; 0 = the card's own) and how it was
    chosen, a sentence for the training report."""

    range_um: float
    how: str

    def text(self, card: AdcConfig = AdcConfig()) -> str:
        """'ADC full scale +-X um (one step Y um): how'."""
        adc = card_for(card, self.range_um)
        return (f"ADC full scale ±{adc.full_scale_um:.4g} µm (one step {adc.um_per_code:.3g} µm): "
                + self.how)


def _one_two_five(x: float) -> float:
    """The smallest 1, 2 or 5 times a power of ten >= x (x > 0)."""
    decade = 10.0 ** math.floor(math.log10(x))
    return next(m * decade for m in (1, 2, 5, 10) if m * decade >= x * (1 - 1e-12))


def choose_range(recs, explicit: float | None = None, card: AdcConfig = AdcConfig()) -> AdcRange:
    """The ADC range for training recordings (module docstring); ValueError for an explicit
    range that is not a positive number."""
    if explicit is not None:
        if not (math.isfinite(explicit) and explicit > 0):
            raise ValueError(f"--adc-full-scale-um {explicit!r}: expected a positive number "
                             "of micrometres")
        return AdcRange(float(explicit), "as given (--adc-full-scale-um)")
    chains = {(r.metadata.get("adc_full_scale_v"), r.metadata.get("probe_sensitivity_v_per_mm"))
              for r in recs}
    if len(chains) == 1 and None not in next(iter(chains)):
        volts, per_mm = (float(v) for v in next(iter(chains)))
        range_um = volts / per_mm * 1e3
        same = math.isclose(range_um, card.full_scale_um, rel_tol=1e-9)
        return AdcRange(0.0 if same else range_um,
                        f"the recordings' sensor chain, ±{volts:g} V at {per_mm:g} V/mm"
                        + (" (the card's own)" if same else ""))
    peak, where = max((float(np.max(np.abs(np.r_[r.y1, r.y2]), initial=0.0)), i)
                      for i, r in enumerate(recs))
    if peak == 0:
        return AdcRange(0.0, "the card's own (every training signal is zero)")
    name = recs[where].metadata.get("path", f"#{where}")
    return AdcRange(_one_two_five(HEADROOM * peak),
                    f"from the training recordings' peak {peak:.3g} µm ({name}) with "
                    f"{20 * math.log10(HEADROOM):.0f} dB headroom (--adc-full-scale-um sets it)")


@dataclass(frozen=True)
class FlatProbe:
    """A probe of one training recording that reads flat after the ADC."""

    recording: int         # index among the training recordings
    probe: str             # 'y1' or 'y2'
    windows: int           # training windows with std below one step
    of: int                # training windows of the recording
    median_std_um: float   # the probe's median window std there
    step_um: float         # one ADC step


def flat_probes(x: np.ndarray, owner: np.ndarray, cfg: FdiConfig,
                card: AdcConfig = AdcConfig()) -> list[FlatProbe]:
    """The probes whose window std (training rows ``x``, recording index ``owner`` per row) is
    below one ADC step of ``card`` at ``cfg.adc_range_um`` in some window: the windows the
    firmware leaves undecided (``probe y1 flat``).  None without the signal lanes (the firmware
    has no window std then, and no flat rule)."""
    cols = flat_features(cfg)
    if cols is None:
        return []
    step = flat_threshold_um(card_for(card, cfg.adc_range_um))
    out = []
    for i in dict.fromkeys(owner.tolist()):
        rows = x[owner == i]
        for probe, col in zip(("y1", "y2"), cols):
            flat = int(np.count_nonzero(rows[:, col] < step))
            if flat:
                out.append(FlatProbe(int(i), probe, flat, len(rows),
                                     float(np.median(rows[:, col])), step))
    return out
