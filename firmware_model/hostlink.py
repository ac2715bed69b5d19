"""The host link: a FIFO of diagnosis records the firmware writes and the PC drains.

One record per decision window per stream.  On the card the FIFO is a word buffer on IOSTRB
(``memmap.DEVICE_ADDRESSES['hostlink_fifo']``); a record is ``record_words`` words (header:
window index, time, class, alarm; then the scores and the selected features).  A full FIFO
drops the record and counts it -- the firmware never blocks in the ISR.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

__all__ = ["DiagnosisRecord", "HostLink", "record_words"]

_HEADER_WORDS = 4


@dataclass(frozen=True)
class DiagnosisRecord:
    """What the firmware emits per window: time (s), class, scores, features, cycles.

    ``stream`` is the index of the recording in the batch, ``window`` the window number,
    ``decision`` the class index (None when no network is loaded; -1,
    firmware_model.undecided.UNDECIDED, with ``label`` 'undecided' when the window's inputs
    cannot carry a diagnosis), ``alarm`` whether the fault alarm is latched after this window,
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


def record_words(n_scores: int, n_features: int) -> int:
    """Words one record takes in the FIFO."""
    return _HEADER_WORDS + n_scores + n_features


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
