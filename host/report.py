"""Text renderings of results for the CLI: confusion matrices in the paper's layout, Table I,
the per-recording verdict of a run (``run`` and ``report``)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

__all__ = ["percent_table", "confusion_json", "confusion_text", "table1_text", "Verdict", "verdict",
           "verdicts", "verdict_text"]


def percent_table(confusion: np.ndarray, undecided=None) -> np.ndarray:
    """The paper's layout: rows = inferred result, columns = true condition, % per column.

    ``undecided`` (windows per true condition, host.evaluate.Evaluation.undecided) adds a last
    row, 'undecided': each column's percentages are then of all its windows, decided or not.
    """
    counts = np.asarray(confusion, dtype=float).T          # [predicted, true]
    if undecided is not None:
        counts = np.vstack([counts, np.asarray(undecided, dtype=float)[None, :]])
    totals = counts.sum(axis=0, keepdims=True)
    return 100.0 * counts / np.where(totals > 0, totals, 1.0)


def confusion_json(labels, confusion: np.ndarray, undecided=None) -> dict:
    """A confusion for ``--json``, oriented as its keys say: ``confusion`` (window counts) and
    ``percent`` both with rows = true condition, columns = result; ``percent`` is of each true
    condition's windows, decided or not, and ``undecided_percent`` the undecided share of
    each true condition's windows (``undecided``: their counts; None: none)."""
    counts = np.asarray(confusion, dtype=np.int64)
    und = np.zeros(len(counts), dtype=np.int64) if undecided is None \
        else np.asarray(undecided, dtype=np.int64)
    totals = (counts.sum(axis=1) + und).astype(float)
    totals[totals == 0] = 1.0
    return {"labels": [str(c) for c in labels], "rows": "true condition", "columns": "result",
            "confusion": counts.tolist(),
            "percent": (100.0 * counts / totals[:, None]).round(2).tolist(),
            "undecided_percent": (100.0 * und / totals).round(2).tolist()}


def confusion_text(labels, ours: np.ndarray, paper=None, title: str = "") -> str:
    """Our percentages (and the paper's, as 'ours/paper') with the average rate of correct
    inference, rows = result, columns = condition; a last row of ``ours`` beyond the labels is
    the undecided windows (percent_table with ``undecided``), never counted as correct."""
    width = max(9, max(len(c) for c in labels) + 1)
    head = "result \\ condition".ljust(19) + "".join(c.rjust(width) for c in labels)
    lines = [title, head] if title else [head]
    rows = list(labels) + ["undecided"] * (len(ours) - len(labels))
    for i, row in enumerate(rows):
        cells = []
        for j in range(len(labels)):
            cell = f"{ours[i, j]:.0f}%"
            if paper is not None and i < len(labels):
                cell += f"/{paper[i][j]:.0f}%"
            cells.append(cell.rjust(width))
        lines.append(row.ljust(19) + "".join(cells))
    avg = float(np.mean(np.diag(ours[:len(labels)])))
    tail = f"average rate of correct inference: {avg:.1f}%"
    if paper is not None:
        tail += f"   (paper: {float(np.mean(np.diag(np.asarray(paper, dtype=float)))):.1f}%)"
    return "\n".join(lines + [tail])


def table1_text(table1) -> str:
    """Table I: our sign and the paper's per fault and feature, with the agreeing count."""
    cols = [c.replace("mean", "x").replace("std", "s") for c in table1.columns]
    lines = ["Table I (ours/paper; + increase, - decrease, * insignificant, 20% threshold)",
             "fault".ljust(16) + "".join(c.rjust(12) for c in cols)]
    for fault, paper in table1.paper.items():
        ours = table1.ours.get(fault, "?" * len(paper))
        lines.append(fault.ljust(16) + "".join(f"{a}/{b}".rjust(12) for a, b in zip(ours, paper)))
    lines.append(f"agreeing cells: {table1.agreeing} of {table1.cells}")
    return "\n".join(lines)


@dataclass(frozen=True)
class Verdict:
    """One recording's windows summed up: classes counted over the decided windows."""

    recording: str
    windows: int
    counts: dict            # class -> decided windows, most first (ties in class order)
    undecided: int
    alarms: int             # times the alarm went from off to on
    first_alarm_s: float | None

    @property
    def decided(self) -> int:
        """Windows with a class."""
        return sum(self.counts.values())

    @property
    def majority(self) -> str | None:
        """The class of most decided windows (None when none was decided)."""
        return next(iter(self.counts), None)

    @property
    def share(self) -> float | None:
        """The majority's fraction of the decided windows."""
        return self.counts[self.majority] / self.decided if self.decided else None

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {"recording": self.recording, "majority": self.majority, "share": self.share,
                "decided": self.decided, "undecided": self.undecided, "windows": self.windows,
                "counts": dict(self.counts), "alarms": self.alarms,
                "first_alarm_s": self.first_alarm_s}


def verdict(recording: str, windows, classes) -> Verdict:
    """The verdict of one recording's window records (dicts with 'class', 'alarm', 't', in
    window order); ``classes`` orders ties."""
    from firmware_model.undecided import UNDECIDED_LABEL
    got = Counter(w["class"] for w in windows if w["class"] != UNDECIDED_LABEL)
    rank = {c: i for i, c in enumerate(classes)}
    counts = dict(sorted(got.items(), key=lambda kv: (-kv[1], rank.get(kv[0], len(rank)))))
    alarms, first, before = 0, None, False
    for w in windows:
        if w["alarm"] and not before:
            alarms += 1
            first = w["t"] if first is None else first
        before = w["alarm"]
    return Verdict(recording, len(windows), counts, len(windows) - sum(counts.values()),
                   alarms, first)


def verdicts(decisions, classes) -> dict:
    """{recording: Verdict} of window records (dicts with 'recording' too), recordings in the
    order they first appear, each one's windows in window order."""
    mine: dict = {}
    for w in decisions:
        mine.setdefault(w["recording"], []).append(w)
    return {name: verdict(name, sorted(ws, key=lambda w: w["window"]), classes)
            for name, ws in mine.items()}


def verdict_text(v: Verdict, *, named: bool = True) -> str:
    """One line: majority class and its share of the decided windows, the other classes,
    undecided windows, alarms and the first alarm's time (``named``: after the recording's
    name)."""
    if v.majority is None:
        head = f"no decided window of {v.windows}"
    else:
        others = ", ".join(f"{c} {n}" for c, n in list(v.counts.items())[1:])
        head = (f"{v.majority} in {v.counts[v.majority]} of {v.decided} decided windows "
                f"({100 * v.share:.1f} %{'; ' + others if others else ''})")
    alarm = (f"{v.alarms} alarm{'s' if v.alarms != 1 else ''}, first at {v.first_alarm_s:.3f} s"
             if v.alarms else "no alarm")
    name = f" {v.recording}" if named else ""
    return f"verdict{name}: {head}, {v.undecided} undecided, {alarm}"
