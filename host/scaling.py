"""Input scaling of the selected features before SONFIN.

Bai et al. 2000 ask for "proper scaling".

Default ``zscore``: offset = training mean, scale = 1 / training std (ddof 0), so the scaled
features have mean 0 and unit variance on the training set.  Chosen because the SONFIN widths
(sigma_init = 0.6, the cap sigma_max) are absolute numbers that mean the same on every feature
only if every feature has the same spread; reference/sonfin.md [P] measured z-scored inputs at
0.97-0.99 accuracy where [0, 1] min-max inputs collapsed to 2-3 rules.  ``minmax`` maps the
training range to [-1, 1] (offset = mid-range, scale = 2 / range) and is offered for bounded
fixed-point inputs.

Either way the target computes x_s = (x - offset) * scale with ``scale`` precomputed here, so no
division runs on the DSP; (offset, scale) are data that go into the network tables
(``firmware_model.tables.InputScaling``, the one definition the exporter, loader and
firmware share).
"""

from __future__ import annotations

import numpy as np

from firmware_model.tables import InputScaling

__all__ = ["fit_scaling", "METHODS"]

METHODS = ("zscore", "minmax")


def fit_scaling(X, feature_names, *, method: str = "zscore") -> InputScaling:
    """Fit the scaling on training features X (N, n).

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
    if method == "zscore":
        offset, spread, span = X.mean(axis=0), X.std(axis=0), 1.0
    else:
        lo, hi = X.min(axis=0), X.max(axis=0)
        offset, spread, span = 0.5 * (lo + hi), hi - lo, 2.0
    flat = spread <= 1e-12 * np.maximum(np.abs(offset), np.finfo(float).tiny)
    if np.any(flat):
        raise ValueError(f"feature {names[int(np.flatnonzero(flat)[0])]!r}: constant over the "
                         "training set, cannot be scaled")
    return InputScaling(offset, span / spread)
