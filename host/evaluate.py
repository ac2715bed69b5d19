"""Recall stage on the host: decision-window features -> SONFIN recall -> confusion matrix.

Recall runs the same dsp kernels as the firmware (features through host.features, the network
through dsp.sonfin quantized to the chosen format); ``fmt='float64'`` is the host reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.arith import make_arith
from dsp.sonfin import quantize_network, recall_batch
from firmware_model.loader import NetworkTables
from host.features import FeatureSet, extract
from host.recording import Recording

__all__ = ["Evaluation", "confusion_matrix", "recall_features", "evaluate"]


@dataclass(frozen=True)
class Evaluation:
    """Per decision window: true and predicted labels, scores; the confusion matrix."""

    labels: tuple[str, ...]
    true: np.ndarray
    predicted: np.ndarray
    scores: np.ndarray
    confusion: np.ndarray          # [true, predicted] counts, in ``labels`` order
    recording: np.ndarray

    @property
    def accuracy(self) -> float:
        """Fraction of windows diagnosed as their true condition."""
        return float(np.trace(self.confusion) / max(1, self.confusion.sum()))


def confusion_matrix(true, predicted, labels) -> np.ndarray:
    """Counts [i, j] of windows of true class labels[i] diagnosed as labels[j]."""
    index = {c: i for i, c in enumerate(labels)}
    m = np.zeros((len(labels), len(labels)), dtype=np.int64)
    for t, p in zip(true, predicted):
        if t not in index:
            raise ValueError(f"condition {t!r} is not one of the network's classes {list(labels)}")
        m[index[t], index[p]] += 1
    return m


def recall_features(tables: NetworkTables, feats: FeatureSet, fmt: str = "float64"):
    """(scores (N, O), predicted labels (N,)) of window features through the network."""
    ar = make_arith(fmt)
    words = quantize_network(ar, tables.network, offset=tables.scaling.offset,
                             scale=tables.scaling.scale)
    scores, _ = recall_batch(ar, words, feats.x[:, list(tables.selection.indices)])
    labels = np.array(tables.network.labels)
    return scores, labels[np.argmax(scores, axis=1)]


def evaluate(tables: NetworkTables, recs: list[Recording], *, fmt: str = "float64",
             feats: FeatureSet | None = None) -> Evaluation:
    """Diagnose every decision window of labelled recordings with the host recall."""
    cfg = tables.config
    feats = extract(recs, cfg, fmt=fmt) if feats is None else feats
    scores, predicted = recall_features(tables, feats, fmt)
    labels = tuple(tables.network.labels)
    return Evaluation(labels, feats.labels, predicted, scores,
                      confusion_matrix(feats.labels, predicted, labels), feats.recording)
