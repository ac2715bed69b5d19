"""The practitioner's spectral baseline: order amplitudes, band levels and DC; nearest centroid
and random forest.

What a condition-monitoring engineer would pick instead of the model-based chain, measured on
the very same recordings and decision sets as the protocol (host.paper).  It is written with
plain numpy / scipy on purpose and uses none of the project's dsp kernels, so it is an
independent, simple method -- not a second implementation of ours.

Features, per decision set and per probe (y1, y2), 8 each, 16 in all (FEATURE_NAMES):

* the order amplitudes at 0.5X, 1X, 2X and 3X: one joint least-squares fit of a constant and
  cos / sin at k * 2 pi f t (k = 0.5, 1, 2, 3) over the set, f the set's mean shaft speed from
  the keyphasor pulses inside it (revolutions / time between the first and last pulse).  A
  joint fit rather than FFT bins, because a 1.2 s set does not hold a whole number of
  revolutions (or of 0.5X periods): the fit has no leakage between the four orders;
* the non-synchronous RMS: sqrt(max(0, variance of the set about its mean - power of the fitted
  order waveform over the set)); by the least-squares projection this is the RMS of the fit's
  residual, i.e. everything not at the four orders;
* the RMS in the 55-100 Hz band, from a Hann-windowed periodogram (scipy.signal.periodogram,
  mean removed), integrated over the band;
* the overall RMS: the standard deviation of the set (the AC level; the probe's DC gap is left
  out, as in an overall-vibration reading);
* the DC level: the set's mean (um), the probe's gap -- the shaft's centreline position, which an
  eddy-current probe reads and a practitioner trends: misalignment and looseness move the shaft
  in its clearance, the AC features above cannot see it.

Decision sets (recall): after the settling time host.features.SETTLE_S, consecutive windows of
``window`` samples -- exactly the boundaries host.features.extract gives the protocol's recall
(host.evaluate), so window i of a record here is window i there.

Training windows: exactly those the protocol's training takes, host.train.training_starts (a
condition with R records takes ceil(128 / R) windows from each, spread through it; the protocol
has one record per condition: its 128 windows, overlapping).

Two classifiers on the same training windows and features, both reported (run_baseline):

* nearest centroid: z-score each feature with the mean and standard deviation of the training
  windows only (a constant feature gets scale 1), one centroid per condition (the mean of its
  training windows in z units), each set diagnosed as the nearest centroid (Euclidean);
* random forest (scikit-learn, the ``baseline`` extra): what a practitioner would run on these
  features.  Hyper-parameters fixed a priori, not tuned on any seed (FOREST_PARAMS): 300 trees,
  scikit-learn's defaults otherwise (unlimited depth, sqrt(16) = 4 features tried per split,
  bootstrap samples), one job; no scaling (a tree splits on thresholds).  ``random_state``
  comes from the run's seed, so a run is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import periodogram

from host.errors import MissingExtra
from host.features import SETTLE_S
from host.recording import Recording
from host.train import training_starts

__all__ = ["ORDERS", "BAND_HZ", "FEATURE_NAMES", "FOREST_PARAMS", "CLASSIFIERS",
           "BaselineModel", "BaselineResult", "Baselines", "recall_starts", "order_fit",
           "window_features", "features", "fit", "fit_forest", "run_baseline", "summarise"]

ORDERS = (0.5, 1.0, 2.0, 3.0)
BAND_HZ = (55.0, 100.0)
_PER_PROBE = ("a0.5x", "a1x", "a2x", "a3x", "nonsync_rms", "band_rms", "overall_rms", "dc")
FEATURE_NAMES = tuple(f"{name}({probe})" for probe in ("y1", "y2") for name in _PER_PROBE)
FOREST_PARAMS = {"n_estimators": 300, "n_jobs": 1}
"""The random forest's settings beside scikit-learn's defaults (module docstring)."""
CLASSIFIERS = {"centroid": "nearest centroid", "forest": "random forest"}
"""Baselines' fields: name -> what a report calls it."""


def recall_starts(n: int, fs: float, window: int, settle_s: float = SETTLE_S) -> np.ndarray:
    """First sample of each decision set of an n-sample record: consecutive windows after
    the settling time (host.features.extract with hop=None)."""
    settle = int(round(settle_s * fs))
    count = (n - settle) // window
    if count < 1:
        raise ValueError(f"recordings of {n} samples are shorter than settling + one window")
    return settle + window * np.arange(count)


def _shaft_hz(rec: Recording, t_start: float, t_end: float) -> float:
    """Mean shaft speed (Hz) over [t_start, t_end] from the keyphasor pulses inside it."""
    kp = rec.keyphasor[(rec.keyphasor >= t_start) & (rec.keyphasor <= t_end)]
    if kp.size < 2:
        name = rec.metadata.get("path") or rec.metadata.get("condition", "?")
        raise ValueError(f"recording {name}: fewer than two keyphasor pulses between "
                         f"{t_start:.3f} s and {t_end:.3f} s; the baseline needs the shaft speed "
                         "of every set")
    return (kp.size - 1) / (kp[-1] - kp[0])


def order_fit(y: np.ndarray, t: np.ndarray, shaft_hz: float,
              orders=ORDERS) -> tuple[np.ndarray, np.ndarray]:
    """(amplitudes (K,), fitted order waveform (N,), mean removed) of a least-squares fit of
    c + sum_k a_k cos(2 pi k f t) + b_k sin(2 pi k f t); amplitude_k = hypot(a_k, b_k)."""
    phase = 2.0 * np.pi * shaft_hz * (t - t[0])
    cols = [np.ones_like(t)]
    for k in orders:
        cols += [np.cos(k * phase), np.sin(k * phase)]
    basis = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    amps = np.hypot(coef[1::2], coef[2::2])
    synchronous = basis[:, 1:] @ coef[1:]
    return amps, synchronous - synchronous.mean()


def _probe_features(y: np.ndarray, t: np.ndarray, shaft_hz: float, fs: float) -> list[float]:
    amps, synchronous = order_fit(y, t, shaft_hz)
    var = float(np.var(y))
    # The order power is the fitted waveform's mean square over this set, not sum(A^2) / 2: a
    # set holds no whole number of periods, and A^2 / 2 misses by up to ~1 % of a 10 um 1X's
    # power, which the square root turns into ~0.8 um of false non-synchronous level.
    nonsync = np.sqrt(max(0.0, var - float(np.mean(synchronous ** 2))))
    f, pxx = periodogram(y, fs=fs, window="hann", detrend="constant", scaling="density")
    band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
    band_rms = np.sqrt(float(np.sum(pxx[band])) * (f[1] - f[0]))
    return [*amps.tolist(), float(nonsync), float(band_rms), float(np.sqrt(var)),
            float(np.mean(y))]


def window_features(rec: Recording, starts, window: int) -> np.ndarray:
    """(len(starts), 16) features (FEATURE_NAMES) of the windows rec[s : s + window]."""
    t = rec.t
    rows = []
    for s in np.asarray(starts, dtype=np.int64):
        sl = slice(int(s), int(s) + window)
        if sl.stop > rec.n:
            raise ValueError(f"window at sample {s} runs past the record's {rec.n} samples")
        # the speed of the set: pulses inside it, widened by half a sample period each side
        f = _shaft_hz(rec, t[sl.start] - 0.5 / rec.fs, t[sl.stop - 1] + 0.5 / rec.fs)
        rows.append(_probe_features(rec.y1[sl], t[sl], f, rec.fs)
                    + _probe_features(rec.y2[sl], t[sl], f, rec.fs))
    return np.array(rows, dtype=float).reshape(-1, len(FEATURE_NAMES))


def features(recs: list[Recording], window: int, *, training: bool = False,
             settle_s: float = SETTLE_S) -> tuple[np.ndarray, np.ndarray]:
    """(x (N, 16), labels (N,)) of labelled recordings: the protocol's decision sets, or with
    ``training`` the protocol's training windows (module docstring)."""
    if not recs:
        raise ValueError("no recordings given")
    if len({r.fs for r in recs}) > 1:
        raise ValueError("the baseline's recordings must share one sample rate")
    xs, labels = [], []
    if training:
        per_record = training_starts(recs, _Geometry(recs[0].fs, window), settle_s=settle_s)
    else:
        per_record = [recall_starts(r.n, r.fs, window, settle_s) for r in recs]
    for r, starts in zip(recs, per_record):
        cond = r.metadata.get("condition", "unknown")
        xs.append(window_features(r, starts, window))
        labels += [cond] * len(starts)
    return np.concatenate(xs), np.array(labels)


@dataclass(frozen=True)
class _Geometry:
    """The two settings of an FdiConfig that host.train.training_starts reads."""

    fs: float
    window: int


@dataclass(frozen=True)
class BaselineModel:
    """Z-score (fitted on training windows only) and one centroid per condition."""

    labels: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    centroids: np.ndarray          # (classes, 16), z units

    def predict(self, x: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, dtype=float) - self.mean) / self.scale
        d = ((z[:, None, :] - self.centroids[None, :, :]) ** 2).sum(axis=-1)
        return np.array(self.labels)[np.argmin(d, axis=1)]


def fit(x: np.ndarray, labels: np.ndarray) -> BaselineModel:
    """The nearest-centroid model of training features x with their condition labels."""
    x = np.asarray(x, dtype=float)
    labels = np.asarray(labels)
    classes = tuple(dict.fromkeys(labels.tolist()))
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    z = (x - mean) / scale
    centroids = np.stack([z[labels == c].mean(axis=0) for c in classes])
    return BaselineModel(classes, mean, scale, centroids)


def fit_forest(x: np.ndarray, labels: np.ndarray, *, seed: int):
    """The random forest (FOREST_PARAMS, ``random_state`` from ``seed``) of training features x
    with their condition labels: a fitted sklearn RandomForestClassifier."""
    try:
        from sklearn.ensemble import RandomForestClassifier
    except ImportError as exc:
        raise MissingExtra("baseline", "the random-forest baseline") from exc
    state = int(np.random.SeedSequence(seed).generate_state(1)[0])
    forest = RandomForestClassifier(**FOREST_PARAMS, random_state=state)
    return forest.fit(np.asarray(x, dtype=float), np.asarray(labels))


@dataclass(frozen=True)
class BaselineResult:
    """Per decision set: true and predicted condition; the confusion [true, predicted]."""

    labels: tuple[str, ...]
    true: np.ndarray
    predicted: np.ndarray
    confusion: np.ndarray

    @classmethod
    def of(cls, labels: tuple[str, ...], true: np.ndarray,
           predicted: np.ndarray) -> BaselineResult:
        index = {c: i for i, c in enumerate(labels)}
        confusion = np.zeros((len(labels),) * 2, dtype=np.int64)
        for tr, pr in zip(true, predicted):
            confusion[index[tr], index[pr]] += 1
        return cls(labels, np.asarray(true), np.asarray(predicted), confusion)

    @property
    def accuracy(self) -> float:
        return float(np.trace(self.confusion) / max(1, self.confusion.sum()))


@dataclass(frozen=True)
class Baselines:
    """Both classifiers' results on the same decision sets (fields named as CLASSIFIERS)."""

    centroid: BaselineResult
    forest: BaselineResult

    @property
    def best(self) -> tuple[str, BaselineResult]:
        """(name, result) of the higher accuracy; a tie goes to the nearest centroid."""
        return max(((n, getattr(self, n)) for n in CLASSIFIERS), key=lambda nr: nr[1].accuracy)


def run_baseline(training: list[Recording], recall: list[Recording], *, window: int,
                 seed: int = 0) -> Baselines:
    """Train both classifiers on the training records' training windows (the forest's
    ``random_state`` from ``seed``), diagnose every decision set of the recall records."""
    x_train, y_train = features(training, window, training=True)
    x, true = features(recall, window)
    labels = tuple(dict.fromkeys(y_train.tolist()))
    unknown = sorted(set(true.tolist()) - set(labels))
    if unknown:
        raise ValueError(f"condition '{unknown[0]}' was not in the baseline's training records")
    centroid = fit(x_train, y_train)
    forest = fit_forest(x_train, y_train, seed=seed)
    return Baselines(BaselineResult.of(labels, true, centroid.predict(x)),
                     BaselineResult.of(labels, true, forest.predict(x)))


def summarise(seeds, runs: list[Baselines]) -> dict:
    """Over the seeds' runs, per classifier (CLASSIFIERS): accuracy_per_seed, accuracy_mean,
    accuracy_sd (ddof=1, None for one seed), accuracy_min, worst_seed; ``best``: the classifier
    of the higher mean (a tie: the nearest centroid)."""
    # imported here: the baseline itself needs no simulator (host.paper imports host.sim)
    from host.paper import seed_summary
    out = {}
    for name in CLASSIFIERS:
        acc = [getattr(r, name).accuracy for r in runs]
        s = seed_summary(seeds, acc)
        out[name] = {"accuracy_per_seed": acc, "accuracy_mean": s["mean"],
                     "accuracy_sd": s["sd"], "accuracy_min": s["min"],
                     "worst_seed": s["worst_seed"]}
    out["best"] = max(CLASSIFIERS, key=lambda n: out[n]["accuracy_mean"])
    return out
