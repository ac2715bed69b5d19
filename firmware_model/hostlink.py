"""The host link: a FIFO of diagnosis records the firmware writes and the PC drains.

One record per decision window per stream.  On the card the FIFO is a word buffer on IOSTRB
(``memmap.DEVICE_ADDRESSES['hostlink_fifo']``); a record is ``record_words`` words, as
:func:`encode_record` gives them and the firmware image writes them (firmware_model.asmgen):

    0   the window index (0, 1, ... since boot)
    1   the sample index of the window's last sample (the host's time t0 + k / fs)
    2   the class word: the class index, or minus the reason word when undecided
        (firmware_model.undecided)
    3   the alarm: 1 latched, 0 not
    4-  each score, then each DI-selected feature, as a single word: RND then STF (TI's
        rounding to nearest, ties toward +inf: ``dsp.formats.c3x.encode``)

A full FIFO drops the record and counts it -- the firmware never blocks in the ISR.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["DiagnosisRecord", "HostLink", "record_words", "encode_record"]

_HEADER_WORDS = 4


@dataclass(frozen=True)
class DiagnosisRecord:
    """What the firmware emits per window: time (s), class, scores, features, cycles.

    ``stream`` is the index of the recording in the batch, ``window`` the window number,
    ``decision`` the class index (None when no network is loaded; -1,
    firmware_model.undecided.UNDECIDED, with ``label`` 'undecided' when the window's inputs
    cannot carry a diagnosis; ``reason_word`` its reason bits), ``alarm`` whether the fault
    alarm is latched after this window,
    ``cycles`` the window-end ISR's cycles, ``keyphasor_lost`` whether some sample of the
    window had no valid shaft angle: the keyphasor not yet valid (fewer than three pulses) or
    lost (no pulse for 1.5 periods); ``reason`` why an undecided window is undecided (e.g.
    'keyphasor lost', 'probe y1 clipped'), None when decided.  On the card the class word
    carries the reason: the class index, or minus the reason word (firmware_model.undecided).
    """

    stream: int
    window: int
    t: float
    decision: int | None
    label: str | None
    scores: tuple[float, ...]
    features: tuple[float, ...]
    alarm: bool
    cycles: int
    keyphasor_lost: bool = False
    reason: str | None = None
    reason_word: int = 0


def record_words(n_scores: int, n_features: int) -> int:
    """Words one record takes in the FIFO."""
    return _HEADER_WORDS + n_scores + n_features


def encode_record(record: DiagnosisRecord, *, sample: int, selection) -> np.ndarray:
    """The FIFO words of ``record`` (module notes): ``sample`` the index of the window's last
    sample, ``selection`` the DI-selected features' indices into ``record.features``."""
    from dsp.formats import c3x
    from firmware_model.undecided import UNDECIDED
    if record.decision is None:
        raise ValueError("a record without a decision (no network loaded) has no FIFO words")
    word = -record.reason_word if record.decision == UNDECIDED else record.decision
    head = [record.window, sample, word, int(record.alarm)]
    values = [*record.scores, *(record.features[int(i)] for i in selection)]
    body = [int(w) for w in np.atleast_1d(c3x.encode(np.array(values, dtype=np.float64)))] \
        if values else []
    return np.array([int(w) & 0xFFFFFFFF for w in head] + body, dtype=np.int64)


class HostLink:
    """Bounded FIFO of records; ``depth`` records, overflow counted in ``dropped``.

    Parameters
    ----------
    depth : int
        Records the FIFO holds before the host drains it.
    """

    def __init__(self, depth: int = 16) -> None:
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
            raise ValueError(f"FIFO depth must be an integer >= 1, got {depth!r}")
        self.depth = depth
        self.dropped = 0
        self._fifo: deque[DiagnosisRecord] = deque()

    def push(self, record: DiagnosisRecord) -> bool:
        """Write a record; False (and counted) if the FIFO is full."""
        if len(self._fifo) >= self.depth:
            self.dropped += 1
            return False
        self._fifo.append(record)
        return True

    def drain(self) -> list[DiagnosisRecord]:
        """Everything in the FIFO, oldest first; the FIFO is empty afterwards."""
        out = list(self._fifo)
        self._fifo.clear()
        return out

    def __len__(self) -> int:
        return len(self._fifo)
