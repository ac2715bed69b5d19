"""Input scaling of the selected features before SONFIN.

Bai et al. 2000 ask for "proper scaling".

Default ``zscore``: offset = training mean, scale = 1 / training std (ddof 0), so the scaled
features have mean 0 and unit variance on the training set.  Chosen because the SONFIN widths
(sigma_init = 0.6, the cap sigma_max) are absolute numbers that mean the same on every feature
only if every feature has the same spread; a synthetic prototype (docs/sonfin.md §5) measured
z-scored inputs at 0.97-0.99 accuracy where [0, 1] min-max inputs collapsed to 2-3 rules.
``minmax`` maps the training range to [-1, 1] (offset = mid-range, scale = 2 / range) and is
offered for bounded fixed-point inputs.

``baseline`` (the training stage's default): offset = the mean of the *normal* windows, scale =
1 / max(the pooled within-condition std (the root mean of each condition's variance), the
feature's tolerance), then x_s = asinh((x - offset) * scale) -- the distance from normal
running in units of the larger of noise and tolerance, on a log scale beyond a few units
(asinh z ~ sign(z) ln 2|z|).  The tolerance (:func:`tolerances`, 25 % of the normal level) is
what an alarm setpoint allows for between machines and restarts: a training run's windows
spread by a fraction of a percent, while another restart of the same design moves the normal
1X by tens of percent (residual unbalance, speed, support stiffness), so in noise units a new
machine's normal running would read as a fault.  A vibration analyst reads levels the same way:
in dB above the machine's baseline.  Why: z-scoring over all conditions lets one extreme
condition set the unit (a loose pedestal moves the probe's DC by 20-90 um where every other
condition stays within 2 um), which squeezes the others together; and a linear scale makes a
fault seen at a higher severity in recall than in training land far from every rule, while on
a log scale it stays next to its own (design seeds, docs/results.md "Scaling").

Either way the target computes x_s = (x - offset) * scale with ``scale`` precomputed here, so no
division runs on the DSP (and asinh by dsp.formats.elementary for ``baseline``); (offset, scale)
are data that go into the network tables (``firmware_model.tables.InputScaling``, the one
definition the exporter, loader and firmware share).
"""

from __future__ import annotations

import numpy as np

from firmware_model.tables import InputScaling

__all__ = ["fit_scaling", "METHODS", "TOLERANCE", "tolerances"]

METHODS = ("zscore", "minmax", "baseline")
TOLERANCE = 0.25
"""One unit of the baseline scale is at least this fraction of the normal level."""
_POSITIONS = ("y1", "y2", "eps1", "eps2")


def tolerances(x_normal, names, selected, *, fraction: float = TOLERANCE) -> np.ndarray:
    """Per selected feature, the change from normal running that counts as one unit.

    A level (std, amplitude, non-synchronous RMS, crest, a coefficient's mean or spread) gets
    ``fraction`` of its normal mean's magnitude; a position (the mean of a probe or of its
    residual: a DC the probe's gap sets) gets ``fraction`` of that lane's normal std -- the
    centreline moving by a quarter of the vibration's spread.  ``x_normal``: the normal
    training windows of every feature ``names``.
    """
    mean = np.abs(np.asarray(x_normal, dtype=float).mean(axis=0))
    out = []
    for name in selected:
        kind, lane = name.split("(", 1)
        lane = lane.rstrip(")")
        if kind == "mean" and lane in _POSITIONS:
            out.append(fraction * mean[list(names).index(f"std({lane})")])
        else:
            out.append(fraction * mean[list(names).index(name)])
    return np.array(out)


def fit_scaling(X, feature_names, *, method: str = "zscore", labels=None,
                floor=None) -> InputScaling:
    """Fit the scaling on training features X (N, n); ``labels`` (N,): each row's condition,
    needed by 'baseline' (its offset is the 'normal' rows' mean).

    Raises ValueError naming the feature when a column is non-finite or constant (a constant
    feature carries no information and would need an infinite scale).
    """
    X = np.asarray(X, dtype=np.float64)
    names = tuple(str(f) for f in feature_names)
    if method not in METHODS:
        raise ValueError(f"unknown scaling method {method!r}; expected one of {METHODS}")
    if X.ndim != 2 or X.shape[1] != len(names) or X.shape[0] < 2:
        raise ValueError(f"X must be (N >= 2, {len(names)}), got shape {X.shape}")
    for j, name in enumerate(names):
        if not np.all(np.isfinite(X[:, j])):
            raise ValueError(f"feature {name!r}: non-finite values")
    if method == "baseline":
        labels = np.asarray(labels if labels is not None else [])
        if labels.shape != (X.shape[0],) or not np.any(labels == "normal"):
            raise ValueError("baseline scaling needs a condition per row, 'normal' among them")
        classes = [X[labels == c] for c in dict.fromkeys(labels.tolist())]
        offset, span = X[labels == "normal"].mean(axis=0), 1.0
        spread = np.sqrt(np.mean([c.var(axis=0) for c in classes], axis=0))
        if floor is not None:
            spread = np.maximum(spread, floor)
    elif method == "zscore":
        offset, spread, span = X.mean(axis=0), X.std(axis=0), 1.0
    else:
        lo, hi = X.min(axis=0), X.max(axis=0)
        offset, spread, span = 0.5 * (lo + hi), hi - lo, 2.0
    flat = spread <= 1e-12 * np.maximum(np.abs(offset), np.finfo(float).tiny)
    if np.any(flat):
        raise ValueError(f"feature {names[int(np.flatnonzero(flat)[0])]!r}: constant over the "
                         "training set, cannot be scaled")
    return InputScaling(offset, span / spread, asinh=method == "baseline")
