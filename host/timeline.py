"""Timeline plot of one recording's diagnosis (``run --plot``, ``report --plot``).

Four panels on one time axis (s, window end times): the class per window as a categorical strip
(undecided windows in grey, on their own row), the scores of every class (undecided windows left
out), the alarm state and the keyphasor speed (rpm).  The title names the recording and carries
its verdict line (host.report.verdict_text).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

__all__ = ["timelines", "timeline", "plot_name"]

_UNDECIDED_GREY = "0.6"


def timelines(folder, decisions, classes) -> list[Path]:
    """One timeline per recording of the window records ``decisions`` (dicts with
    'recording', 'window' too) in ``folder``; the paths written."""
    from host.report import verdict_text, verdicts

    folder, taken, paths = Path(folder), set(), []
    for name, v in verdicts(decisions, classes).items():
        mine = sorted((w for w in decisions if w["recording"] == name), key=lambda w: w["window"])
        paths.append(timeline(name, mine, classes, verdict_text(v, named=False),
                              folder / plot_name(name, taken)))
    return paths


def plot_name(recording: str, taken: set) -> str:
    """``timeline_<stem>.png``, with ``_2``, ``_3`` ... when another recording has the stem."""
    stem = Path(recording).stem or "recording"
    name, k = f"timeline_{stem}.png", 2
    while name in taken:
        name, k = f"timeline_{stem}_{k}.png", k + 1
    taken.add(name)
    return name


def timeline(recording: str, windows, classes, verdict: str, path) -> Path:
    """Write the timeline PNG of one recording's window records (dicts with 't', 'class',
    'scores', 'alarm', 'rpm', in window order) to ``path``; the alarm state holds from the end
    of the window that set it."""
    from firmware_model.undecided import UNDECIDED_LABEL
    from host.plots import plt, save_figure

    t = np.array([w["t"] for w in windows], dtype=float)
    colours = {c: plt.get_cmap("tab10").colors[i % 10] for i, c in enumerate(classes)}
    colours[UNDECIDED_LABEL] = _UNDECIDED_GREY
    rows = list(classes) + [UNDECIDED_LABEL]
    width = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    with plt.rc_context({"font.size": 11, "axes.titlesize": 12, "legend.fontsize": 10}):
        fig, (a_cls, a_sc, a_al, a_rpm) = plt.subplots(
            4, 1, figsize=(11, 8.5), sharex=True, layout="constrained",
            gridspec_kw={"height_ratios": [2.2, 3.0, 0.8, 1.6]})
        for w, end in zip(windows, t):
            a_cls.barh(rows.index(w["class"]), width, left=end - width, height=0.8,
                       color=colours.get(w["class"], _UNDECIDED_GREY), lw=0)
        a_cls.set_yticks(range(len(rows)), rows)
        a_cls.set_ylim(len(rows) - 0.5, -0.5)
        a_cls.set_ylabel("class")
        a_cls.grid(axis="x", alpha=0.3)
        decided = np.array([w["class"] != UNDECIDED_LABEL for w in windows])
        scores = np.array([w["scores"] for w in windows], dtype=float).reshape(len(t), -1)
        for j, c in enumerate(classes[:scores.shape[1]]):
            a_sc.plot(t, np.where(decided, scores[:, j], np.nan), marker=".", lw=1.4,
                      color=colours[c], label=c)
        a_sc.set_ylabel("score")
        a_sc.grid(alpha=0.3)
        a_sc.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        alarm = np.array([bool(w["alarm"]) for w in windows], dtype=float)
        a_al.fill_between(t, alarm, step="post", color="crimson", alpha=0.8, lw=0)
        a_al.set_yticks([0, 1], ["off", "on"])
        a_al.set_ylim(-0.1, 1.1)
        a_al.set_ylabel("alarm")
        rpm = np.array([np.nan if w["rpm"] is None else w["rpm"] for w in windows], dtype=float)
        a_rpm.plot(t, rpm, marker=".", lw=1.4, color="0.2")
        a_rpm.set_ylabel("speed [rpm]")
        a_rpm.grid(alpha=0.3)
        a_rpm.set_xlabel("time [s] (window end)")
        fig.suptitle(f"{recording}\n" + "\n".join(textwrap.wrap(verdict, 110)), fontsize=12)
        return save_figure(fig, path, dpi=90)
