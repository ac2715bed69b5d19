"""PNG plots of the results (matplotlib, Agg backend): one function per figure, each writes a file.

Figures follow the paper where it has one: coefficient traces per condition (Figs. 9, 11), DI
feature densities (Fig. 7: every feature, the rejected ones in grey with why); plus the confusion
matrix, the cycle budget of the firmware's kernels and the probe orbits.  Every axis carries its
unit.
"""

from __future__ import annotations

import io
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from host.atomic_write import write_atomic  # noqa: E402

__all__ = ["coefficient_traces", "di_densities", "confusion_heatmap", "cycle_budget", "orbits",
           "save_figure", "feature_unit"]

_UNITS = {"omega01": "rad/s", "omega02": "rad/s", "xi1": "1", "xi2": "1", "e": "µm",
          "y1": "µm", "y2": "µm", "eps1": "µm", "eps2": "µm",
          "a1": "1", "a2": "1", "b1": "µm", "b2": "µm", "b3": "µm", "b4": "µm"}
"""Units of the coefficients and window lanes (DT: a of y(k-1), y(k-2); b of the forcing
normalised by omega_ref^2, dsp.rotor_models.dt_forcing)."""
_COLOURS = plt.get_cmap("tab10").colors


def save_figure(fig, path, *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` as PNG whole or not at all (host.atomic_write), close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    png = io.BytesIO()
    try:
        fig.savefig(png, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return write_atomic(path, png.getvalue())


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


def di_densities(samples: dict, di, path) -> Path:
    """Gaussian densities of every feature per condition with their 2-sigma regions (paper
    Fig. 7); ``di`` (host.di.DiReport) names the selected features and why each other one was
    rejected (drawn in grey)."""
    names = list(di.features)
    cols = min(6, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.9 * cols, 2.35 * rows), squeeze=False,
                             layout="constrained")
    for a, feat in zip(axes.ravel(), names):
        j = names.index(feat)
        chosen = feat in di.selected
        lo = min(v[:, j].min() for v in samples.values())
        hi = max(v[:, j].max() for v in samples.values())
        grid = np.linspace(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), 400)
        for b, (cond, v) in enumerate(samples.items()):
            m, s = v[:, j].mean(), max(v[:, j].std(ddof=1), 1e-12 * max(1.0, abs(hi)))
            colour = _COLOURS[b % 10] if chosen else "0.55"
            a.plot(grid, np.exp(-0.5 * ((grid - m) / s) ** 2) / (s * np.sqrt(2 * np.pi)),
                   color=colour, lw=1.2 if chosen else 0.8, label=cond)
            if chosen:
                a.axvspan(m - 2 * s, m + 2 * s, color=colour, alpha=0.08)
        unit = feature_unit(feat)
        a.set_title("\n".join([feat, *textwrap.wrap(_di_why(di, feat), 36)]), fontsize=9,
                    color="black" if chosen else "0.4")
        a.set_xlabel(f"[{unit}]", fontsize=9, color="black" if chosen else "0.4")
        a.tick_params(labelsize=8, colors="black" if chosen else "0.5")
        a.set_yticks([])
        if j % cols == 0:
            a.set_ylabel("density", fontsize=9)
        if not chosen:
            a.set_facecolor("0.95")
    for a in axes.ravel()[len(names):]:
        a.axis("off")
    first = next(a for a, f in zip(axes.ravel(), names) if f in di.selected)
    handles, labels = first.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(6, len(samples)),
               fontsize=10)
    fig.suptitle(f"DI method: feature densities per condition (2σ regions shaded); selected "
                 f"{len(di.selected)} of {len(names)}, rejected in grey with why "
                 f"(shift ≥ {di.shift:.0%} of normal and {di.n_sigma:g}σ regions apart, "
                 "for some fault)", fontsize=11)
    return save_figure(fig, path, dpi=80)


def _di_why(di, feat: str) -> str:
    """Selected: the faults it tells apart (Table I sign); rejected: the test it failed."""
    vs = [di.verdicts[feat, c] for c in di.faults]
    if feat in di.selected:
        return "selected: " + ", ".join(f"{v.direction}{v.fault}" for v in vs if v.keep)
    best = max(v.rel_shift for v in vs)
    if not any(v.shift_ok for v in vs):
        return f"rejected: largest shift {100 * best:.3g} % < {di.shift:.0%}"
    if not any(v.separated for v in vs):
        return f"rejected: {di.n_sigma:g}σ regions overlap for all faults"
    return "rejected: no fault both shifted and apart"


def feature_unit(name: str) -> str:
    """The unit of a window feature (host.features.feature_names): its lane's unit."""
    lane = name[name.index("(") + 1:name.rindex(")")] if "(" in name else name
    if name.startswith(("amp(", "nonsync(", "band_rms(")):
        return "µm"
    if name.startswith(("crest(", "kurt(")):
        return "1"
    return _UNITS.get(lane.split("_")[0], "")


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
