"""Text renderings of results for the CLI: confusion matrices in the paper's layout, Table I."""

from __future__ import annotations

import numpy as np

__all__ = ["percent_table", "confusion_text", "table1_text"]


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
