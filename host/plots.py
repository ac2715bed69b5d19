"""PNG plots of the results (matplotlib, Agg backend): one function per figure, each writes a file.

Figures follow the paper where it has one: coefficient traces per condition (Figs. 9, 11), DI
feature densities (Fig. 7); plus the confusion matrix, the cycle budget of the firmware's
kernels and the probe orbits.  Every axis carries its unit.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["coefficient_traces", "di_densities", "confusion_heatmap", "cycle_budget", "orbits",
           "save_figure"]

_UNITS = {"omega01": "rad/s", "omega02": "rad/s", "xi1": "1", "xi2": "1", "e": "µm"}
_COLOURS = plt.get_cmap("tab10").colors


def save_figure(fig, path, *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` whole or not at all (a temporary file renamed), close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def coefficient_traces(t, coef, names, conditions, path, *, settle_s: float = 0.0,
                       title="") -> Path:
    """Each coefficient against time, one line per condition (paper Figs. 9 and 11).

    The settling time is shaded and left out of the axis range, so the start-up transient of
    the estimator does not flatten the traces.
    """
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.0 * len(names)), sharex=True,
                             layout="constrained")
    steady = t >= settle_s
    for a, name in zip(np.atleast_1d(axes), names):
        j = names.index(name)
        for b, cond in enumerate(conditions):
            a.plot(t, coef[:, b, j], lw=0.9, color=_COLOURS[b % 10], label=cond)
        lo, hi = np.percentile(coef[steady, :, j], [0.5, 99.5])
        pad = 0.08 * (hi - lo) or 1e-9
        a.set_ylim(lo - pad, hi + pad)
        if settle_s > 0:
            a.axvspan(t[0], settle_s, color="0.85", alpha=0.6, lw=0)
        a.set_ylabel(f"{name} [{_UNITS.get(name, '')}]")
        a.grid(alpha=0.3)
    axes[0].legend(ncol=min(6, len(conditions)), fontsize=8, loc="upper right")
    axes[0].set_title(title or "Estimated process coefficients per condition")
    axes[-1].set_xlabel("time [s]" + ("  (grey: estimator settling)" if settle_s > 0 else ""))
    return save_figure(fig, path)


def di_densities(samples: dict, names, selected, path, *, max_features: int = 6) -> Path:
    """Gaussian densities of features per condition with their 2-sigma regions (paper Fig. 7)."""
    show = list(selected[:max_features]) or list(names[:max_features])
    cols = min(3, len(show))
    rows = -(-len(show) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.2 * rows), squeeze=False,
                             layout="constrained")
    for a, feat in zip(axes.ravel(), show):
        j = list(names).index(feat)
        lo = min(v[:, j].min() for v in samples.values())
        hi = max(v[:, j].max() for v in samples.values())
        grid = np.linspace(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), 400)
        for b, (cond, v) in enumerate(samples.items()):
            m, s = v[:, j].mean(), max(v[:, j].std(ddof=1), 1e-12 * max(1.0, abs(hi)))
            a.plot(grid, np.exp(-0.5 * ((grid - m) / s) ** 2) / (s * np.sqrt(2 * np.pi)),
                   color=_COLOURS[b % 10], label=cond)
            a.axvspan(m - 2 * s, m + 2 * s, color=_COLOURS[b % 10], alpha=0.08)
        a.set_title(f"{feat}{'  (selected)' if feat in selected else ''}", fontsize=9)
        a.set_xlabel("feature value")
        a.set_ylabel("density [1/unit]")
    for a in axes.ravel()[len(show):]:
        a.axis("off")
    handles, names_ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names_, loc="outside lower center", ncol=min(6, len(samples)), fontsize=8)
    fig.suptitle("DI method: feature densities per condition, 2σ regions shaded")
    return save_figure(fig, path)


def confusion_heatmap(percent: np.ndarray, labels, path, *, title="") -> Path:
    """Rows = inferred result, columns = true condition, % of each column (paper Tables II-V)."""
    fig, a = plt.subplots(figsize=(1.1 * len(labels) + 2.5, 1.0 * len(labels) + 1.5),
                          layout="constrained")
    im = a.imshow(percent, cmap="Blues", vmin=0, vmax=100)
    for i in range(len(labels)):
        for j in range(len(labels)):
            a.text(j, i, f"{percent[i, j]:.0f}", ha="center", va="center",
                   color="white" if percent[i, j] > 60 else "black", fontsize=9)
    a.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
    a.set_yticks(range(len(labels)), labels)
    a.set_xlabel("true condition")
    a.set_ylabel("inferred result")
    a.set_title(title or "Diagnosis")
    fig.colorbar(im, ax=a, label="% of the condition's experiments")
    return save_figure(fig, path)


def cycle_budget(kernels: dict, budget: int, path, *, title="") -> Path:
    """Mean and worst cycles per call of each firmware kernel, beside the sample-period budget."""
    names = list(kernels)
    mean = np.array([kernels[n][0] for n in names], dtype=float)
    worst = np.array([kernels[n][1] for n in names], dtype=float)
    fig, a = plt.subplots(figsize=(8, 0.45 * len(names) + 1.8), layout="constrained")
    y = np.arange(len(names))
    a.barh(y, worst, color="#c9d6ea", label="worst call")
    a.barh(y, mean, color="#3b6ea8", label="mean call")
    a.set_yticks(y, names)
    a.invert_yaxis()
    a.set_xscale("log")
    a.axvline(budget, color="crimson", lw=1.5, label=f"sample period budget ({budget:,} cycles)")
    a.set_xlabel("cycles per call (log scale)")
    a.set_title(title or "Firmware cycles per kernel")
    a.legend(fontsize=8, loc="lower right")
    return save_figure(fig, path)


def orbits(recs, path, *, seconds: float = 0.4) -> Path:
    """Probe orbit y2 against y1 per condition (the last ``seconds`` of each record)."""
    cols = min(3, len(recs))
    rows = -(-len(recs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.6 * rows), squeeze=False,
                             layout="constrained")
    for a, rec in zip(axes.ravel(), recs):
        n = int(seconds * rec.fs)
        a.plot(rec.y1[-n:], rec.y2[-n:], lw=0.8, marker=".", ms=2)
        a.set_aspect("equal", adjustable="datalim")
        a.set_title(rec.metadata.get("condition", ""), fontsize=9)
        a.set_xlabel("y1, horizontal [µm]")
        a.set_ylabel("y2, vertical [µm]")
        a.grid(alpha=0.3)
    for a in axes.ravel()[len(recs):]:
        a.axis("off")
    fig.suptitle(f"Probe orbits ({seconds:g} s at {recs[0].fs:g} Hz)")
    return save_figure(fig, path)
