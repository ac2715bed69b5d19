"""Recall stage on the host: decision-window features -> SONFIN recall -> confusion matrix.

Recall runs the same dsp kernels as the firmware (features through host.features, the network
through dsp.sonfin quantized to the chosen format); ``fmt='float64'`` is the host reference.

The firmware's undecided rule (firmware_model.undecided) is applied to the same windows: a
window whose selected features need the shaft angle while the keyphasor was not valid or lost
in some sample, or whose probe sat at an ADC rail (the default card, AdcConfig(), at the tables'
input range ``adc_range_um``) for more than
half the window, or was flat (std below one ADC step), is predicted ``'undecided'``.  Undecided
windows are not a class: they stay out of the confusion matrix, are counted per true condition
in ``Evaluation.undecided``, and count as not correct in the accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.formats import make_arith
from dsp.sonfin import quantize_network, recall_batch
from dsp.trace.compiled_chain import keyphasor_run
from firmware_model.adc import AdcConfig, adc_codes, card_for
from firmware_model.loader import NetworkTables
from firmware_model.undecided import (
    UNDECIDED_LABEL,
    at_rails,
    flat_features,
    flat_threshold_um,
    needs_keyphasor,
    reason_text,
    window_reasons,
)
from host.features import SETTLE_S, FeatureSet, extract, keyphasor_inputs
from host.recording import Recording

__all__ = ["Evaluation", "confusion_matrix", "decision_counts", "recall_features",
           "undecided_reasons", "evaluate"]


@dataclass(frozen=True)
class Evaluation:
    """Per decision window: true and predicted labels (or 'undecided'), scores, the reason of
    each undecided window ('' when decided); the confusion matrix of the decided windows and
    the undecided count per true condition."""

    labels: tuple[str, ...]
    true: np.ndarray
    predicted: np.ndarray
    scores: np.ndarray
    confusion: np.ndarray          # [true, predicted] counts, in ``labels`` order
    recording: np.ndarray
    undecided: np.ndarray | None = None     # [true] counts of undecided windows
    reasons: np.ndarray | None = None       # per window: why undecided, '' when decided

    @property
    def accuracy(self) -> float:
        """Fraction of windows diagnosed as their true condition (undecided: not correct)."""
        und = 0 if self.undecided is None else int(self.undecided.sum())
        return float(np.trace(self.confusion) / max(1, self.confusion.sum() + und))


def confusion_matrix(true, predicted, labels) -> np.ndarray:
    """Counts [i, j] of windows of true class labels[i] diagnosed as labels[j]."""
    index = {c: i for i, c in enumerate(labels)}
    m = np.zeros((len(labels), len(labels)), dtype=np.int64)
    for t, p in zip(true, predicted):
        if t not in index:
            raise ValueError(f"condition '{t}' is not one of the network's classes "
                             f"({', '.join(map(str, labels))})")
        if p == UNDECIDED_LABEL:
            raise ValueError("an undecided window is not a class: count it with decision_counts")
        m[index[t], index[p]] += 1
    return m


def decision_counts(true, predicted, labels) -> tuple[np.ndarray, np.ndarray]:
    """(confusion [true, predicted] of the decided windows, undecided windows per true class)."""
    true, predicted = np.asarray(true), np.asarray(predicted)
    undecided = predicted == UNDECIDED_LABEL
    m = confusion_matrix(true[~undecided], predicted[~undecided], labels)
    index = {c: i for i, c in enumerate(labels)}
    counts = np.zeros(len(labels), dtype=np.int64)
    for t in true[undecided]:
        if t not in index:
            raise ValueError(f"condition '{t}' is not one of the network's classes "
                             f"({', '.join(map(str, labels))})")
        counts[index[t]] += 1
    return m, counts


def recall_features(tables: NetworkTables, feats: FeatureSet, fmt: str = "float64"):
    """(scores (N, O), predicted labels (N,)) of window features through the network."""
    ar = make_arith(fmt)
    words = quantize_network(ar, tables.network, offset=tables.scaling.offset,
                             scale=tables.scaling.scale, asinh=tables.scaling.asinh)
    scores, _ = recall_batch(ar, words, feats.x[:, list(tables.selection.indices)])
    labels = np.array(tables.network.labels)
    return scores, labels[np.argmax(scores, axis=1)]


def undecided_reasons(tables: NetworkTables, recs: list[Recording], feats: FeatureSet, *,
                      settle_s: float = SETTLE_S, adc: AdcConfig = AdcConfig()) -> np.ndarray:
    """The reason word (firmware_model.undecided) of every row of ``feats`` (the consecutive
    decision windows of ``recs``, as host.features.extract gives them): the keyphasor's
    valid/lost flags over each window (dsp.keyphasor in float64), the samples of each probe at a
    rail of ``adc`` (its range set to the tables' ``adc_range_um``, firmware_model.adc.card_for)
    and, with the signal lanes, the window std of y1, y2 against one ADC step."""
    cfg = tables.config
    adc = card_for(adc, cfg.adc_range_um)
    need = needs_keyphasor(cfg, tables.selection.indices)
    flat = flat_features(cfg)
    settle, n_w = int(round(settle_s * cfg.fs)), cfg.window
    out = np.zeros(len(feats.x), dtype=np.int64)
    for i, rec in enumerate(recs):
        rows = np.flatnonzero(feats.recording == i)
        if not rows.size:
            continue
        span = slice(settle, settle + len(rows) * n_w)
        pulse, delta = keyphasor_inputs(rec)
        kp = keyphasor_run(pulse[:, None], delta[:, None], fs=cfg.fs, ar=make_arith("float64"))
        no_angle = (~kp["valid"] | kp["lost"])[span, 0].reshape(len(rows), n_w).any(1)
        rails = np.stack([at_rails(adc_codes(y[span], adc).codes, adc)
                          .reshape(len(rows), n_w).sum(1) for y in (rec.y1, rec.y2)])
        y_std = None if flat is None else feats.x[rows][:, list(flat)].T
        out[rows] = window_reasons(no_angle=no_angle, needs_angle=need, rails=rails,
                                   window=n_w, y_std=y_std, flat=flat_threshold_um(adc))
    return out


def evaluate(tables: NetworkTables, recs: list[Recording], *, fmt: str = "float64",
             feats: FeatureSet | None = None) -> Evaluation:
    """Diagnose every decision window of labelled recordings with the host recall; windows
    the firmware's rule leaves undecided are predicted 'undecided' (:func:`undecided_reasons`;
    ``feats`` given: the consecutive decision windows of ``recs``)."""
    cfg = tables.config
    feats = extract(recs, cfg, fmt=fmt) if feats is None else feats
    scores, predicted = recall_features(tables, feats, fmt)
    words = undecided_reasons(tables, recs, feats)
    reasons = np.array([reason_text(w) or "" for w in words], dtype=object)
    predicted = np.array([UNDECIDED_LABEL if w else c for w, c in zip(words, predicted)])
    labels = tuple(tables.network.labels)
    confusion, undecided = decision_counts(feats.labels, predicted, labels)
    return Evaluation(labels, feats.labels, predicted, scores, confusion, feats.recording,
                      undecided, reasons)
