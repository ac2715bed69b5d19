"""Training stage (paper section II): features -> DI selection -> scaling -> SONFIN -> tables.

The paper's protocol: 12 s of each condition, 128 samples of each feature per condition for the
DI method and for SONFIN.  Here a "sample" of a feature is one window's mean or std, taken from
windows starting every ``hop`` samples through the training recording (the same window kernel
the firmware runs at its decision windows), so 128 windows per condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.tables import FdiConfig, FeatureSelection, InputScaling
from host.di import DiReport, di_select
from host.exporter import export_tables
from host.features import SETTLE_S, FeatureSet, extract
from host.recording import Recording
from host.scaling import fit_scaling
from host.sim.rigs import CONDITIONS
from host.sonfin.train import TrainingReport, train_sonfin

__all__ = ["Trained", "training_hop", "train", "export"]

SAMPLES_PER_CONDITION = 128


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


def training_hop(n_samples: int, cfg: FdiConfig, *, per_condition: int = SAMPLES_PER_CONDITION,
                 settle_s: float = SETTLE_S) -> int:
    """Window step that yields ``per_condition`` windows from one recording of n samples."""
    usable = n_samples - int(round(settle_s * cfg.fs)) - cfg.window
    if usable < 0:
        raise ValueError(f"training recordings of {n_samples} samples are shorter than the "
                         f"settling time plus one {cfg.window}-sample window")
    return max(1, usable // max(1, per_condition - 1))


def train(recs: list[Recording], cfg: FdiConfig, *, seed: int = 0,
          per_condition: int = SAMPLES_PER_CONDITION, epochs: int = 10,
          di_shift: float = 0.2, di_sigma: float = 2.0) -> Trained:
    """Run the training stage on labelled recordings (one or more per condition)."""
    found = dict.fromkeys(r.metadata.get("condition", "unknown") for r in recs)
    labels = tuple([c for c in CONDITIONS if c in found] + [c for c in found if c not in CONDITIONS])
    if "normal" not in labels or len(labels) < 2:
        raise ValueError(f"training needs 'normal' and at least one fault; got {list(labels)}")
    hop = training_hop(min(r.n for r in recs), cfg, per_condition=per_condition)
    feats = extract(recs, cfg, hop=hop)
    keep = _first_per_condition(feats, per_condition)
    feats = FeatureSet(feats.x[keep], feats.names, feats.labels[keep], feats.recording[keep])
    samples = {c: feats.x[feats.labels == c] for c in labels}
    di = di_select(samples, feats.names, shift=di_shift, n_sigma=di_sigma)
    if not di.selected:
        raise ValueError("the DI method selected no feature: no fault differs from normal by "
                         f"{di_shift:.0%} with separated {di_sigma:g}-sigma regions")
    idx = tuple(feats.names.index(f) for f in di.selected)
    fitted = fit_scaling(feats.x[:, idx], di.selected)
    x = fitted.apply(feats.x[:, idx])
    y = np.array([labels.index(c) for c in feats.labels])
    net, report = train_sonfin(x, y, labels=labels, rng=np.random.default_rng(seed),
                               epochs=epochs)
    return Trained(cfg, labels, feats, di, FeatureSelection(idx, di.selected), fitted, net,
                   report)


def export(trained: Trained, number_format: str) -> bytes:
    """The network-tables image of a trained network in ``number_format``."""
    return export_tables(trained.network, config=trained.config, selection=trained.selection,
                         scaling=trained.scaling, number_format=number_format)


def _first_per_condition(feats: FeatureSet, n: int) -> np.ndarray:
    """Row indices of the first n windows of each condition (in recording, then time order)."""
    keep = []
    for c in dict.fromkeys(feats.labels):
        rows = np.flatnonzero(feats.labels == c)
        keep.extend(rows[:n])
    return np.array(sorted(keep))
