"""What a replay of the firmware hands a user, as ``rotorfdi run`` and ``rotorfdi fleet`` write it:
window records as JSON-ready dicts (:class:`Windows`), the streamed diagnosis log
(:class:`Log`) and the degraded-input flags of a recording (:func:`input_flags`).

Degraded inputs (docs/reliability.md): a recording whose header declares ADC samples clipped at
acquisition, a keyphasor with fewer than three pulses (speed and angle never valid: every window
whose features need them is undecided), and each keyphasor gap longer than 1.5 revolutions (the
firmware's dropout rule) with the decision windows it overlaps.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from firmware_model.undecided import UNDECIDED
from host.errors import RecordingError

__all__ = ["input_flags", "flag_line", "Windows", "Log"]


def input_flags(rec, name: str, fdi, settle_s: float) -> list[dict]:
    """Degraded-mode flags of one recording (see the module docstring)."""
    flags = []
    for key in ("adc_clipped_y1", "adc_clipped_y2"):
        text = str(rec.metadata.get(key, "0")).strip() or "0"
        if not (text.isascii() and text.isdigit()):
            raise RecordingError(name, f"{text[:20]!r} is not a sample count", field=key)
        n = int(text)
        if n > 0:
            flags.append({"recording": name, "flag": "adc_clipped_at_acquisition",
                          "field": key, "samples": n})
    kp = np.asarray(rec.keyphasor, dtype=float)
    if kp.size < 3:
        flags.append({"recording": name, "flag": "keyphasor_never_valid", "pulses": int(kp.size),
                      "detail": "speed and shaft angle never valid: every window whose "
                                "features need them is undecided (keyphasor lost)"})
        return flags
    t_end = rec.t0 + (rec.n - 1) / rec.fs
    period = np.diff(kp)
    gaps = [(s, e, p) for s, e, p in zip(kp[1:-1], kp[2:], period[:-1]) if e - s > 1.5 * p]
    if t_end - kp[-1] > 1.5 * period[-1]:
        gaps.append((kp[-1], t_end, period[-1]))
    settle, window = int(round(settle_s * fdi.fs)), fdi.window
    last = (rec.n - settle) // window - 1
    for s, e, p in gaps:
        k0 = int(np.ceil((s + 1.5 * p - rec.t0) * rec.fs))
        k1 = int(np.floor((e - rec.t0) * rec.fs))
        w0, w1 = max(0, (k0 - settle) // window), min(last, (k1 - settle) // window)
        flags.append({"recording": name, "flag": "keyphasor_lost",
                      "t_from": round(float(s + 1.5 * p), 9), "t_to": round(float(e), 9),
                      "windows": [int(w0), int(w1)] if w0 <= w1 else []})
    return flags


def flag_line(flag: dict) -> str:
    """One degraded-input flag (:func:`input_flags`) as a line of text output."""
    detail = ", ".join(f"{k} {v}" for k, v in flag.items() if k not in ("recording", "flag"))
    return f"DEGRADED {flag['recording']}: {flag['flag']} ({detail})"


class Windows:
    """Window records as JSON-ready dicts: class names, margin, keyphasor speed."""

    def __init__(self, recs, names, classes, window: int) -> None:
        self.names, self.classes = names, list(classes)
        self.pulses = [np.asarray(r.keyphasor, dtype=float) for r in recs]
        self.spans = [window / r.fs for r in recs]

    def record(self, r) -> dict:
        """The summary's decision dict of one DiagnosisRecord."""
        return {"recording": self.names[r.stream], "window": r.window, "t": round(r.t, 9),
                "class": r.label, "reason": r.reason, "margin": _margin(r),
                "scores": list(r.scores), "alarm": r.alarm,
                "keyphasor_lost": r.keyphasor_lost, "rpm": self.rpm(r.stream, r.t)}

    def log_line(self, r) -> dict:
        """The log's line: the decision dict, the class names, features, cycles, stream."""
        return {**self.record(r), "stream": r.stream, "classes": self.classes,
                "features": list(r.features), "cycles": r.cycles}

    def rpm(self, stream: int, t: float) -> float | None:
        """Mean speed (rpm) over the pulses in the window ending at ``t``; None with < 2."""
        p = self.pulses[stream]
        p = p[(p > t - self.spans[stream]) & (p <= t)]
        return round(60.0 * (p.size - 1) / (p[-1] - p[0]), 6) if p.size > 1 else None


def _margin(r) -> float | None:
    """Best score minus the second (None for an undecided window)."""
    if r.decision is None or r.decision == UNDECIDED or len(r.scores) < 2:
        return None
    best, second = sorted(r.scores)[-1:-3:-1]
    return float(best - second)


class Log:
    """JSON-lines diagnosis log: written to ``<path>.part``, renamed when the run is whole."""

    def __init__(self, path: Path, windows: Windows) -> None:
        self.path, self.part, self.windows = path, path.with_name(path.name + ".part"), windows
        self.fh = open(self.part, "w", encoding="utf-8")

    def write(self, rec) -> None:
        self.fh.write(json.dumps(self.windows.log_line(rec)) + "\n")
        self.fh.flush()

    def close(self, *, whole: bool) -> None:
        self.fh.close()
        if whole:
            os.replace(self.part, self.path)
