"""The undecided rule: a window whose inputs cannot carry a diagnosis gets no class.

A decision window is *undecided* -- decision :data:`UNDECIDED`, a reason instead of a class --
when any of these holds (bits of the reason word, in the order they are named):

    KEYPHASOR   1   the DI-selected features need the shaft angle and the window's keyphasor
                    flag is set: in some sample of the window the angle was not valid (fewer
                    than three pulses seen yet, dsp.keyphasor ``valid`` off) or lost (no pulse
                    for 1.5 periods).  Before the keyphasor is valid phi, phi', phi'' are
                    zero, so the CT/DT coefficients (their forcing regressors come from phi),
                    the order amplitudes, the non-synchronous RMS and the residual statistics
                    are computed from zeros;
    CLIPPED_Y1  2   more than half of the window's samples of probe y1 (y2) read a code at
    CLIPPED_Y2  4   either ADC rail (hardware front end only: the card counts them);
    FLAT_Y1     8   the window's standard deviation of probe y1 (y2) is below one ADC step
    FLAT_Y2    16   (:func:`flat_threshold_um`): a dead probe (only with the ``signal`` lanes,
                    which give the firmware std(y1), std(y2)).

Which features need the keyphasor is fixed by the pipeline layout (host.features.feature_names
gives the order; firmware_model.tables.n_coefficients, n_window_lanes): the mean/std of every
model coefficient (the RLS regressors hold the forcing terms of phi, or the DT forcing f1, f2
of phi), then with ``signal`` the mean/std of y1 and y2 -- the only angle-free features --,
then the order amplitudes and the signal features (all of phi or of the RLS residual).  The
chip knows the selection's indices, not the names: :func:`needs_keyphasor` derives the flag
from the indices at boot.  A selection of angle-free features only decides normally whatever
the keyphasor does.

The probe rules hold whatever the selection (every selection reads both probes' signals
through the chain).  The reason text names every reason; a clipped probe is not also called
flat (a probe stuck at a rail is both, the clipping says why).

Cost (priced through the Ledger as the instructions they are): per sample, with the hardware
front end, :data:`RAILS_MIX` (kernel 'rails': two compares with the rail codes per channel
and a conditional count); per window end, :func:`decision_mix` adds to the alarm update the
reason word (AND of the flag with the boot-time constant, the count and std compares), the
class word (the negated reason when undecided), the held run count and the cleared flags.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from firmware_model.adc import AdcConfig
from firmware_model.tables import FdiConfig, n_coefficients

__all__ = ["UNDECIDED", "UNDECIDED_LABEL", "KEYPHASOR", "CLIPPED", "FLAT", "REASONS",
           "FLAT_IDEAL_UM", "angle_free_features", "needs_keyphasor", "flat_features",
           "flat_threshold_um", "at_rails", "window_reasons", "reason_text", "RAILS_MIX",
           "decision_mix"]

UNDECIDED = -1
"""The decision index of an undecided window (not a class)."""
UNDECIDED_LABEL = "undecided"
"""Its label in records, logs and reports."""
KEYPHASOR = 1
CLIPPED = (2, 4)              # y1, y2
FLAT = (8, 16)                # y1, y2
REASONS = ((KEYPHASOR, "keyphasor lost"), (CLIPPED[0], "probe y1 clipped"),
           (CLIPPED[1], "probe y2 clipped"), (FLAT[0], "probe y1 flat"),
           (FLAT[1], "probe y2 flat"))
"""Reason bits and their text, in the order the text names them."""
FLAT_IDEAL_UM = 1e-3
"""Flat-probe threshold of the ideal front end (no ADC step): 1 nm, far below any eddy-current
probe's resolution (a constant input gives a window std of 0 up to the format's rounding)."""

RAILS_MIX = Counter({"LDI": 2, "CMPI": 4, "LDIcond": 4, "ADDI": 2, "STI": 2})
"""Per sample, per channel: LDI 0 (the hit), CMPI low rail, LDIEQ 1, CMPI high rail, LDIEQ 1,
ADDI3 hit + count (memory operand), STI count -- two channels."""


def angle_free_features(fdi: FdiConfig) -> frozenset[int]:
    """Indices of the window features that do not use the shaft angle: mean(y1), std(y1),
    mean(y2), std(y2) with the ``signal`` lanes, else none."""
    if not fdi.signal:
        return frozenset()
    first = 2 * n_coefficients(fdi)
    return frozenset(range(first, first + 4))


def needs_keyphasor(fdi: FdiConfig, indices) -> bool:
    """Whether a selection (feature indices) needs a valid shaft angle."""
    free = angle_free_features(fdi)
    return any(int(i) not in free for i in indices)


def flat_features(fdi: FdiConfig) -> tuple[int, int] | None:
    """Indices of std(y1), std(y2) among the window features, or None without ``signal``."""
    if not fdi.signal:
        return None
    first = 2 * n_coefficients(fdi)
    return first + 1, first + 3


def flat_threshold_um(adc: AdcConfig | None) -> float:
    """The std below which a probe is flat: one ADC step (um per code) of the hardware front
    end, :data:`FLAT_IDEAL_UM` of the ideal one (None)."""
    return FLAT_IDEAL_UM if adc is None else float(adc.um_per_code)


def at_rails(codes, adc: AdcConfig) -> np.ndarray:
    """Bool per code: at either rail of the converter."""
    lo, hi = adc.code_range
    codes = np.asarray(codes)
    return (codes == lo) | (codes == hi)


def window_reasons(*, no_angle, needs_angle: bool, rails=None, window: int | None = None,
                   y_std=None, flat: float | None = None) -> np.ndarray:
    """The reason words (int, the flags' shape) of window ends.

    Parameters
    ----------
    no_angle : bool array (...)
        The window's keyphasor flag (some sample without a valid angle).
    needs_angle : bool
        :func:`needs_keyphasor` of the selection.
    rails : int array (2, ...), optional
        Samples of y1, y2 at a rail in the window (hardware front end).
    window : int
        Samples per window (with ``rails``).
    y_std : array (2, ...), optional
        The window's std of y1, y2 (with the ``signal`` lanes).
    flat : float
        The flat threshold (with ``y_std``).
    """
    no_angle = np.asarray(no_angle, dtype=bool)
    out = np.where(no_angle & bool(needs_angle), KEYPHASOR, 0).astype(np.int64)
    if rails is not None:
        rails = np.asarray(rails)
        for bit, n in zip(CLIPPED, rails):
            out |= np.where(2 * n > window, bit, 0)
    if y_std is not None:
        for bit, s in zip(FLAT, y_std):
            out |= np.where(np.asarray(s) < flat, bit, 0)
    return out


def reason_text(word: int) -> str | None:
    """The reasons of a reason word, '; '-joined (a clipped probe not also called flat), or
    None for 0 (decided)."""
    word = int(word)
    for clip, fl in zip(CLIPPED, FLAT):
        if word & clip:
            word &= ~fl
    names = [text for bit, text in REASONS if word & bit]
    return "; ".join(names) if names else None


def decision_mix(*, rails: bool, flat: bool) -> Counter:
    """The undecided rule's instructions per window end (added to the alarm update).

    Always: LDI the window's keyphasor flag, AND the boot-time needs-angle constant (bit 0),
    CMPI reason 0, NEGI reason and LDINE it into the class word, LDINE to hold the run count
    of an undecided window, STI 0 to the flag.  With ``rails``, per probe: LDI the count,
    LDI 0, CMPI half the window, LDIGT the bit, OR, and STI 0 to the count.  With ``flat``,
    per probe: LDI 0, LDF std, CMPF the threshold, LDILT the bit, OR.
    """
    mix = Counter({"LDI": 1, "AND": 1, "CMPI": 1, "NEGI": 1, "LDIcond": 2, "STI": 1})
    if rails:
        mix += Counter({"LDI": 4, "CMPI": 2, "LDIcond": 2, "OR": 2, "STI": 2})
    if flat:
        mix += Counter({"LDI": 2, "LDF": 2, "CMPF": 2, "LDIcond": 2, "OR": 2})
    return mix
