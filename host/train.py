"""Training stage (paper section II): features -> DI selection -> scaling -> SONFIN -> tables.

The paper's protocol: 12 s of each condition, 128 samples of each feature per condition for the
DI method and for SONFIN.  Here a "sample" of a feature is one window's mean or std, taken from
windows starting every ``hop`` samples through a training recording (the same window kernel
the firmware runs at its decision windows).

Every training recording contributes: a condition with R recordings takes an equal share of
ceil(128 / R) windows from each of them, spread through each recording by a hop computed for
that recording's length (``training_hop``), so at least 128 windows per condition.  With one
recording per condition (the paper's protocol) that is the 128 windows of it, as before.

``heldout`` measures what the training windows cannot: the accuracy on windows the training
stage never saw (features, DI, scaling and SONFIN all fitted without them) -- leave one
recording out where a condition has several recordings, the last third of the recording held
out where it has one (``heldout_split``).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.loader import load_tables
from firmware_model.tables import FdiConfig, FeatureSelection, InputScaling
from host.acquisition import flat_probes
from host.conditions import known_conditions
from host.di import DiReport, di_select, strongest
from host.errors import RecordingError
from host.evaluate import confusion_matrix, recall_features
from host.exporter import export_tables
from host.features import SETTLE_S, FeatureSet, extract, window_offsets
from host.phase_features import phase_features
from host.recording import Recording, keyphasor_synthesised, span
from host.scaling import fit_scaling, tolerances
from host.sonfin.fit import TrainingReport, train_sonfin

__all__ = ["SAMPLES_PER_CONDITION", "RecordingWindows", "Trained", "training_hop",
           "condition_labels", "recording_name", "training_starts", "decision_starts",
           "training_windows", "train", "training_confusion", "export", "Fold", "HeldOutSplit",
           "heldout_split", "fold_training", "HeldOut", "heldout"]

SAMPLES_PER_CONDITION = 128
MAX_INPUTS = 20
"""The most DI-selected features the network reads (host.di.strongest): the recall's cost
grows with inputs x rules, and the window end runs inside the sample ISR (docs/firmware.md)."""
SONFIN_SETTINGS = dict(sigma_init=1.5, f_in=0.01, f_in_min=1e-4, sigma_min=1.0)
"""SONFIN's first-rule width, width floor and rule-generation threshold (start, floor) on the
baseline-scaled inputs (host.scaling 'baseline': asinh of the distance from normal, one unit at
least the feature's restart tolerance, host.scaling.tolerances).  The floor keeps every rule at
least one tolerance unit wide, so no rule hugs the one training recording; the first width 1.5
(3.0 before the tolerance) gives the rules room to grow one per condition on the tighter scale.
Chosen on the design seeds 1-5 under plant variation (docs/results.md "Calibrated decisions")."""


@dataclass(frozen=True)
class RecordingWindows:
    """How many training windows one recording gave (``recording``: its metadata 'path', or
    '#i', its index among the training recordings)."""

    recording: str
    condition: str
    windows: int


@dataclass(frozen=True)
class Trained:
    """Everything the training stage decided, ready to export."""

    config: FdiConfig
    labels: tuple[str, ...]
    features: FeatureSet
    di: DiReport
    selection: FeatureSelection
    scaling: InputScaling
    network: SonfinNetwork
    report: TrainingReport
    windows: tuple[RecordingWindows, ...] = ()
    synthesised: tuple[str, ...] = ()      # recordings whose keyphasor was synthesised
    excluded: tuple[str, ...] = ()         # features left out for it (host.phase_features)


def training_hop(n_samples: int, cfg: FdiConfig, *, per_condition: int = SAMPLES_PER_CONDITION,
                 settle_s: float = SETTLE_S) -> int:
    """Window step that yields ``per_condition`` windows from one recording of n samples."""
    usable = n_samples - int(round(settle_s * cfg.fs)) - cfg.window
    if usable < 0:
        raise ValueError(f"training recordings of {n_samples} samples are shorter than the "
                         f"settling time plus one {cfg.window}-sample window")
    return max(1, usable // max(1, per_condition - 1))


def _condition(rec: Recording) -> str:
    return rec.metadata.get("condition", "unknown")


def recording_name(rec: Recording, index: int) -> str:
    """A recording's name in reports: its metadata 'path', or '#index'."""
    return str(rec.metadata.get("path", f"#{index}"))


def condition_labels(recs: list[Recording]) -> tuple[str, ...]:
    """The classes of labelled recordings, in the known conditions' order (host.conditions),
    then the others as found; needs 'normal' and a fault."""
    labels = _ordered(dict.fromkeys(_condition(r) for r in recs))
    if "normal" not in labels or len(labels) < 2:
        raise ValueError(f"training needs 'normal' and at least one fault; got {list(labels)}")
    return labels


def _ordered(found) -> tuple[str, ...]:
    """Condition names in the known conditions' order, then the others as given."""
    known = known_conditions()
    return tuple([c for c in known if c in found] + [c for c in found if c not in known])


def _plan(recs: list[Recording], cfg: FdiConfig, per_condition: int,
          settle_s: float) -> list[tuple[int, int]]:
    """(share, hop) of each recording: ceil(per_condition / R) windows of a condition with R
    recordings, the hop that spreads that many through the recording's length."""
    count = Counter(_condition(r) for r in recs)
    plan = []
    for r in recs:
        share = math.ceil(per_condition / count[_condition(r)])
        plan.append((share, training_hop(r.n, cfg, per_condition=share, settle_s=settle_s)))
    return plan


def _grid_starts(n: int, cfg: FdiConfig, hop: int | None, settle_s: float) -> np.ndarray:
    """Start samples (in the recording) of the windows host.features.extract gives, in its
    row order: consecutive windows after settling (hop None), or with every offset o < N of
    step hop added (host.features.window_offsets, as extract replays them; training_windows
    checks the row count against it)."""
    settle = int(round(settle_s * cfg.fs))
    k = n - settle
    offsets = window_offsets(k, cfg, hop)
    start = (np.arange(k // cfg.window)[:, None] * cfg.window + np.array(offsets)[None, :]).ravel()
    start = np.sort(start, kind="stable")
    return settle + start[start + cfg.window <= k]


def decision_starts(n: int, cfg: FdiConfig, *, settle_s: float = SETTLE_S) -> np.ndarray:
    """Start samples of a recording's consecutive decision windows (extract with hop=None)."""
    return _grid_starts(n, cfg, None, settle_s)


def training_starts(recs: list[Recording], cfg: FdiConfig, *,
                    per_condition: int = SAMPLES_PER_CONDITION,
                    settle_s: float = SETTLE_S) -> list[np.ndarray]:
    """Start samples (in its recording) of every window the training stage takes from each
    recording; window j spans samples [s_j, s_j + cfg.window)."""
    return [_grid_starts(r.n, cfg, hop, settle_s)[:share]
            for r, (share, hop) in zip(recs, _plan(recs, cfg, per_condition, settle_s))]


def _window_rows(recs: list[Recording], cfg: FdiConfig, hops: list[int],
                 cache: dict | None) -> tuple[list[np.ndarray], tuple[str, ...]]:
    """Feature rows of each recording's windows every hops[i] and the feature names;
    recordings of one hop run as one extract call.  ``cache`` (held-out folds) keeps the rows
    per (recording object, hop)."""
    cache = {} if cache is None else cache
    by_hop: dict[int, list[int]] = {}
    for i, (r, h) in enumerate(zip(recs, hops)):
        if (id(r), h) not in cache:
            by_hop.setdefault(h, []).append(i)
    for h, idx in by_hop.items():
        feats = extract([recs[i] for i in idx], cfg, hop=h)
        for j, i in enumerate(idx):      # the entry holds the recording: its id stays unique
            cache[id(recs[i]), h] = (recs[i], feats.x[feats.recording == j], feats.names)
    got = [cache[id(r), h] for r, h in zip(recs, hops)]
    return [rows for _, rows, _ in got], got[0][2]


def training_windows(recs: list[Recording], cfg: FdiConfig, *,
                     per_condition: int = SAMPLES_PER_CONDITION, cache: dict | None = None
                     ) -> tuple[FeatureSet, tuple[RecordingWindows, ...]]:
    """The training set: each recording's share of windows (``training_starts``), rows in
    recording order, and how many windows each recording gave."""
    plan = _plan(recs, cfg, per_condition, SETTLE_S)
    rows, names = _window_rows(recs, cfg, [hop for _, hop in plan], cache)
    x, labels, owner, counts = [], [], [], []
    for i, (r, (share, hop), got) in enumerate(zip(recs, plan, rows)):
        if len(got) != len(_grid_starts(r.n, cfg, hop, SETTLE_S)):
            raise RuntimeError("host.features windowing no longer matches host.train's window "
                               "starts (_grid_starts)")
        take = got[:share]
        x.append(take)
        labels += [_condition(r)] * len(take)
        owner += [i] * len(take)
        counts.append(RecordingWindows(recording_name(r, i), _condition(r), len(take)))
    return (FeatureSet(np.concatenate(x), names, np.array(labels), np.array(owner)),
            tuple(counts))


def train(recs: list[Recording], cfg: FdiConfig, *, seed: int = 0,
          per_condition: int = SAMPLES_PER_CONDITION, epochs: int = 10,
          di_shift: float = 0.2, di_sigma: float = 2.0, max_inputs: int = MAX_INPUTS,
          cache: dict | None = None) -> Trained:
    """Run the training stage on labelled recordings (one or more per condition).

    ``cache``: a dict shared by calls on the same Recording objects (the held-out folds), so a
    recording's windows are computed once per hop.  A probe flat after the ADC in a training
    window is refused (RecordingError naming the recording and probe, host.acquisition); with a
    synthesised keyphasor in some recording the phase features are not offered to the DI
    selection (host.phase_features)."""
    labels = condition_labels(recs)
    feats, counts = training_windows(recs, cfg, per_condition=per_condition, cache=cache)
    _refuse_flat(feats, counts, cfg)
    synthesised = tuple(recording_name(r, i) for i, r in enumerate(recs)
                        if keyphasor_synthesised(r))
    excluded = phase_features(cfg) if synthesised else ()
    offered = [i for i, n in enumerate(feats.names) if n not in excluded]
    samples = {c: feats.x[feats.labels == c][:, offered] for c in labels}
    di = di_select(samples, tuple(feats.names[i] for i in offered), shift=di_shift,
                   n_sigma=di_sigma)
    if not di.selected:
        raise ValueError("the DI method selected no feature: no fault differs from normal by "
                         f"{di_shift:.0%} with separated {di_sigma:g}-sigma regions")
    floor = tolerances(feats.x[feats.labels == "normal"], feats.names, di.selected)
    scaling = fit_scaling(feats.x[:, [feats.names.index(f) for f in di.selected]], di.selected,
                          method="baseline", labels=feats.labels, floor=floor)
    selected = strongest(di, dict(zip(di.selected, 1.0 / scaling.scale)), max_inputs)
    keep = [di.selected.index(f) for f in selected]
    idx = tuple(feats.names.index(f) for f in selected)
    fitted = InputScaling(scaling.offset[keep], scaling.scale[keep], asinh=scaling.asinh)
    x = fitted.apply(feats.x[:, idx])
    y = np.array([labels.index(c) for c in feats.labels])
    net, report = train_sonfin(x, y, labels=labels, rng=np.random.default_rng(seed),
                               epochs=epochs, **SONFIN_SETTINGS)
    return Trained(cfg, labels, feats, di, FeatureSelection(idx, selected), fitted, net,
                   report, counts, synthesised, excluded)


def _refuse_flat(feats: FeatureSet, counts, cfg: FdiConfig) -> None:
    """RecordingError for the first probe that reads flat after the ADC (host.acquisition)."""
    flat = flat_probes(feats.x, feats.recording, cfg)
    if flat:
        f = flat[0]
        raise RecordingError(counts[f.recording].recording, f"probe {f.probe} is flat after the "
                             f"ADC in {f.windows} of {f.of} training windows (median window std "
                             f"{f.median_std_um:.3g} µm, one ADC step {f.step_um:.3g} µm): the "
                             "firmware leaves such windows undecided; set the range nearer the "
                             "signal (train --adc-full-scale-um)", field=f"{f.probe}_um")


def training_confusion(trained: Trained) -> np.ndarray:
    """[true, predicted] counts of the training windows recalled through the trained network's
    float64 tables (what 'accuracy on its own training windows' counts)."""
    tables = load_tables(export(trained, "float64"))
    _, predicted = recall_features(tables, trained.features)
    return confusion_matrix(trained.features.labels, predicted, trained.labels)


def export(trained: Trained, number_format: str) -> bytes:
    """The network-tables image of a trained network in ``number_format``."""
    return export_tables(trained.network, config=trained.config, selection=trained.selection,
                         scaling=trained.scaling, number_format=number_format)


# -- held-out accuracy ------------------------------------------------------------------------

@dataclass(frozen=True)
class Fold:
    """One training run of the held-out estimate: ``train`` = (recording index, samples used
    from its start), ``test`` = (recording index, first held-out sample): the recording's
    decision windows starting there or later are recalled."""

    train: tuple[tuple[int, int], ...]
    test: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class HeldOutSplit:
    """The folds and a sentence saying how they were made."""

    method: str
    folds: tuple[Fold, ...]


def heldout_split(recs: list[Recording]) -> HeldOutSplit:
    """How ``heldout`` splits labelled recordings into training and held-out data.

    A condition with several recordings: leave one recording out -- one fold per recording,
    trained on every other recording (all conditions), recalling all of that recording's
    decision windows.  Conditions with one recording: one fold that trains on the first two
    thirds (samples [0, n - n // 3)) of each of their recordings, with every recording of the
    other conditions whole, and recalls the decision windows starting in the last third.
    """
    conds = [_condition(r) for r in recs]
    count = Counter(conds)
    multi = [i for i, c in enumerate(conds) if count[c] > 1]
    single = [i for i, c in enumerate(conds) if count[c] == 1]
    folds = [Fold(tuple((j, r.n) for j, r in enumerate(recs) if j != i), ((i, 0),))
             for i in multi]
    order = _ordered(count)
    parts = []
    if multi:
        many = [c for c in order if count[c] > 1]
        parts.append(f"leave-one-recording-out for {', '.join(many)} ({len(multi)} recordings): "
                     "for each recording, trained on all other recordings of every condition, "
                     "recalled on all of its consecutive decision windows")
    if single:
        cut = {i: recs[i].n - recs[i].n // 3 for i in single}
        folds.append(Fold(tuple((j, cut.get(j, r.n)) for j, r in enumerate(recs)),
                          tuple((i, cut[i]) for i in single)))
        few = [c for c in order if count[c] == 1]
        parts.append(f"last third held out for {', '.join(few)} (one recording each): trained "
                     "on the first two thirds (samples [0, n - n // 3)) of each such recording"
                     + (" and every recording of the other conditions" if multi else "")
                     + ", recalled on the consecutive decision windows starting in its last "
                     "third (no training window reaches into it)")
    return HeldOutSplit("; ".join(parts), tuple(folds))


@dataclass(frozen=True)
class HeldOut:
    """Held-out decision windows: true and predicted labels, owning recording, confusion."""

    method: str
    labels: tuple[str, ...]
    true: np.ndarray
    predicted: np.ndarray
    recording: np.ndarray
    confusion: np.ndarray          # [true, predicted] counts, in ``labels`` order
    folds: int

    @property
    def accuracy(self) -> float:
        """Fraction of held-out windows diagnosed as their true condition."""
        return float(np.trace(self.confusion) / max(1, self.confusion.sum()))


def fold_training(recs: list[Recording], fold: Fold,
                  pieces: dict | None = None) -> list[Recording]:
    """A fold's training recordings: each its first n samples (``pieces`` keeps the cut
    recordings across folds, so they are cut, and their windows computed, once)."""
    pieces = {} if pieces is None else pieces
    return [recs[i] if n >= recs[i].n else pieces.setdefault((i, n), span(recs[i], 0, n))
            for i, n in fold.train]


def heldout(recs: list[Recording], cfg: FdiConfig, *, number_format: str = "c3x",
            seed: int = 0, per_condition: int = SAMPLES_PER_CONDITION, epochs: int = 10,
            di_shift: float = 0.2, di_sigma: float = 2.0, progress=None) -> HeldOut:
    """Held-out accuracy (``heldout_split``): each fold runs the whole training stage on its
    training data only, exports the tables in ``number_format`` and recalls its held-out
    decision windows through them.  ``progress()`` is called once per fold."""
    labels = condition_labels(recs)
    split = heldout_split(recs)
    tested = sorted({i for f in split.folds for i, _ in f.test})
    decision = extract([recs[i] for i in tested], cfg, hop=None)
    rows = {i: decision.x[decision.recording == j] for j, i in enumerate(tested)}
    if any(len(rows[i]) != len(decision_starts(recs[i].n, cfg)) for i in tested):
        raise RuntimeError("host.features decision windows no longer match host.train's "
                           "window starts (_grid_starts)")
    pieces: dict[tuple[int, int], Recording] = {}
    cache: dict = {}
    true, predicted, owner = [], [], []
    for fold in split.folds:
        trained = train(fold_training(recs, fold, pieces), cfg, seed=seed,
                        per_condition=per_condition, epochs=epochs, di_shift=di_shift,
                        di_sigma=di_sigma, cache=cache)
        tables = load_tables(export(trained, number_format))
        for i, first in fold.test:
            x = rows[i][decision_starts(recs[i].n, cfg) >= first]
            if not len(x):
                raise ValueError(f"recording {recording_name(recs[i], i)}: no decision window "
                                 "in its held-out part")
            cond = _condition(recs[i])
            _, p = recall_features(tables, FeatureSet(x, decision.names,
                                                      np.array([cond] * len(x)),
                                                      np.full(len(x), i)))
            true += [cond] * len(x)
            predicted += list(p)
            owner += [i] * len(x)
        if progress is not None:
            progress()
    true, predicted = np.array(true), np.array(predicted)
    return HeldOut(split.method, labels, true, predicted, np.array(owner),
                   confusion_matrix(true, predicted, labels), len(split.folds))
