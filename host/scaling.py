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
(asinh z ~ sign(z) ln 2|z|).  The tolerance (:func:`tolerances`) is what an alarm setpoint
allows for between machines and restarts: a training run's windows spread by a fraction of a
percent, while another restart of the same design moves its normal running by far more, so in
noise units a new machine's normal running would read as a fault.  How much depends on what
the feature measures (:func:`feature_family`): what a restart changes most is the residual
unbalance -- its size by tens of percent (re-assembly, a thermal bow, a balance weight) and its
angle to the keyphasor completely -- so the synchronous response's levels get 25 % of their
normal level, and the 1X phasor's in-phase and quadrature parts (the DT forcing coefficients'
means) the phasor's whole magnitude; everything else (the dynamics' coefficients, the residuals,
the non-synchronous content, the shape factors) changes with support stiffness, damping and
temperature by a few percent and gets 10 %.  A vibration analyst reads levels the same way: in
dB above the machine's baseline, with a wider band on 1X than on the noise floor.  Why not one
fraction for all: at 25 % everywhere a faulty bearing's non-synchronous RMS, 35 % above normal
against 1-2 % between restarts, was 1.4 units from normal, while one restart's 1X phasor parts
swung by 3 units (design seeds, docs/results.md "Calibrated decisions").  Why the asinh and the
normal offset: z-scoring over all conditions lets one extreme condition set the unit (a loose
pedestal moves the probe's DC by 20-90 um where every other condition stays within 2 um), which
squeezes the others together; and a linear scale makes a fault seen at a higher severity in
recall than in training land far from every rule, while on a log scale it stays next to its own
(design seeds, docs/results.md "Scaling").

Either way the target computes x_s = (x - offset) * scale with ``scale`` precomputed here, so no
division runs on the DSP (and asinh by dsp.formats.elementary for ``baseline``); (offset, scale)
are data that go into the network tables (``firmware_model.tables.InputScaling``, the one
definition the exporter, loader and firmware share).
"""

from __future__ import annotations

import numpy as np

from firmware_model.tables import InputScaling

__all__ = ["fit_scaling", "METHODS", "SYNC_TOLERANCE", "LEVEL_TOLERANCE", "feature_family",
           "tolerances"]

METHODS = ("zscore", "minmax", "baseline")
SYNC_TOLERANCE = 0.25
"""One unit of a synchronous level (and of a position: of its lane's normal spread)."""
LEVEL_TOLERANCE = 0.10
"""One unit of every other level: a fraction of its normal mean."""
_POSITIONS = ("y1", "y2", "eps1", "eps2")
_SYNC_LEVELS = ("std(y1)", "std(y2)", "amp(y1,1X)", "amp(y2,1X)", "band_rms(y1)",
                "band_rms(y2)", "mean(e)")


def feature_family(name: str) -> str:
    """What a restart does to the feature ``name`` (module docstring):

    'position'  the mean of a probe or of its residual: a DC the probe's gap sets;
    'phasor'    the mean of a DT forcing coefficient b_j of probe p: the in-phase or quadrature
                part of that probe's 1X response against the keyphasor (dsp.rotor_models;
                b1, b2 a pair, and b3, b4 with eq. 45's lags);
    'sync'      a level of the synchronous response: the probe's AC spread (1X dominates it),
                its 1X amplitude, the CT unbalance estimate e, the 55-95 Hz band's RMS (a
                second-order band-pass still passes 0.31 of a 25 Hz 1X, dsp.band);
    'level'     everything else."""
    kind, lane = name.split("(", 1)
    lane = lane.rstrip(")")
    if kind == "mean" and lane in _POSITIONS:
        return "position"
    if kind == "mean" and lane[:1] == "b" and "_" in lane:
        return "phasor"
    return "sync" if name in _SYNC_LEVELS else "level"


def tolerances(x_normal, names, selected, *, sync: float = SYNC_TOLERANCE,
               level: float = LEVEL_TOLERANCE) -> np.ndarray:
    """Per selected feature, the change from normal running that counts as one unit.

    By :func:`feature_family`: a position gets ``sync`` of its lane's normal std (the
    centreline moving by a quarter of the vibration's spread); a phasor part the magnitude of
    its probe's normal phasor, |(mean b1_p, mean b2_p)| (a restart turns the residual
    unbalance to any angle; the pair b3, b4 for b3 and b4); a synchronous level ``sync`` of
    its normal mean's magnitude; any other level ``level`` of it.  ``x_normal``: the normal
    training windows of every feature ``names``.
    """
    names = list(names)
    mean = np.abs(np.asarray(x_normal, dtype=float).mean(axis=0))

    def normal(feature):
        return mean[names.index(feature)]

    out = []
    for name in selected:
        family = feature_family(name)
        lane = name.split("(", 1)[1].rstrip(")")
        if family == "position":
            out.append(sync * normal(f"std({lane})"))
        elif family == "phasor":
            term, probe = lane.split("_", 1)
            j = 2 * ((int(term[1:]) - 1) // 2) + 1        # b1, b2 -> 1; b3, b4 -> 3
            out.append(float(np.hypot(normal(f"mean(b{j}_{probe})"),
                                      normal(f"mean(b{j + 1}_{probe})"))))
        else:
            out.append((sync if family == "sync" else level) * normal(name))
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
