"""host.train: every training recording contributes its share of windows, and the held-out
split keeps every held-out window out of the training stage."""

import math

import numpy as np
import pytest

import host.train as T
from dsp.formats import make_arith
from firmware_model.target import TargetConfig, window_features
from host.features import SETTLE_S, coefficients, default_config, extract, window_offsets
from host.sim import simulate

CONDS = ("normal", "imbalance", "misalignment")
SECONDS = 5.0
WINDOW = 100


@pytest.fixture(scope="module")
def cfg():
    return default_config("ct", window=WINDOW)


@pytest.fixture(scope="module")
def recs():
    """Three restarts of three conditions, 5 s each: {condition: [r0, r1, r2]}."""
    out = {}
    for c in CONDS:
        out[c] = []
        for k in range(3):
            rec = simulate("rotor-kit", c, seconds=SECONDS, seed=11, restart=k)
            rec.metadata["path"] = f"{c}_r{k}.csv"
            out[c].append(rec)
    return out


def _one(recs):
    return [recs[c][0] for c in CONDS]


def _three(recs):
    return [r for c in CONDS for r in recs[c]]


def _first_128_per_condition(recs, cfg):
    """The selection before every recording contributed: one hop for the shortest recording,
    then the first 128 windows of each condition."""
    feats = extract(recs, cfg, hop=T.training_hop(min(r.n for r in recs), cfg))
    keep = sorted(i for c in dict.fromkeys(feats.labels)
                  for i in np.flatnonzero(feats.labels == c)[:T.SAMPLES_PER_CONDITION])
    return feats.x[keep], feats.labels[keep], feats.recording[keep]


def test_three_recordings_per_condition_each_give_an_equal_share(recs, cfg):
    three, one = _three(recs), _one(recs)
    trained3 = T.train(three, cfg, seed=0, epochs=2)
    trained1 = T.train(one, cfg, seed=0, epochs=2)
    assert T.export(trained3, "c3x") != T.export(trained1, "c3x")
    share = math.ceil(T.SAMPLES_PER_CONDITION / 3)
    assert [w.windows for w in trained3.windows] == [share] * len(three)
    assert [w.recording for w in trained3.windows] == [r.metadata["path"] for r in three]
    assert [w.condition for w in trained3.windows] == [c for c in CONDS for _ in range(3)]
    assert sum(w.windows for w in trained3.windows) == len(trained3.features.x)
    for c in CONDS:
        assert np.sum(trained3.features.labels == c) == 3 * share >= T.SAMPLES_PER_CONDITION
    np.testing.assert_array_equal(np.bincount(trained3.features.recording), [share] * 9)


def test_one_recording_per_condition_selects_the_same_rows_as_before(recs, cfg):
    x_old, labels_old, owner_old = _first_128_per_condition(_one(recs), cfg)
    feats, counts = T.training_windows(_one(recs), cfg)
    np.testing.assert_array_equal(feats.x, x_old)
    np.testing.assert_array_equal(feats.labels, labels_old)
    np.testing.assert_array_equal(feats.recording, owner_old)
    assert [w.windows for w in counts] == [T.SAMPLES_PER_CONDITION] * len(CONDS)


def test_recordings_of_different_lengths_each_give_their_share(recs, cfg):
    short = T.fold_training(recs["normal"], T.Fold(((0, 700),), ()))[0]
    mixed = [short] + recs["normal"][1:] + _one(recs)[1:]
    feats, counts = T.training_windows(mixed, cfg)
    assert [w.windows for w in counts] == [43, 43, 43, 128, 128]
    starts = T.training_starts(mixed, cfg)
    assert starts[0][-1] + WINDOW <= 700 and starts[1][-1] + WINDOW > 700   # own spread each
    assert len(feats.x) == sum(len(s) for s in starts)


def test_training_starts_are_where_the_windows_are(recs, cfg):
    """The start samples training_starts reports are those of the rows training takes: the
    firmware's own window ends for the training grid (window_features: the sample each
    window's record says ended it), rows equal; and through the ideal front end, whose
    per-sample coefficients host.features.coefficients computes from the same exact
    micrometres, each row's mean(omega01) is the mean of the coefficient over
    [start, start + window)."""
    rec = recs["imbalance"][1]
    feats, _ = T.training_windows([rec], cfg, per_condition=40)
    (starts,) = T.training_starts([rec], cfg, per_condition=40)
    hop = T.training_hop(rec.n, cfg, per_condition=40)
    settle = int(round(SETTLE_S * cfg.fs))
    ((ended, rows),) = window_features([rec], cfg, config=TargetConfig(fmt="float64"),
                                       offsets=window_offsets(rec.n - settle, cfg, hop))
    np.testing.assert_array_equal(starts, ended[:40])
    np.testing.assert_array_equal(feats.x, rows[:40])
    ideal = TargetConfig(frontend="ideal")
    coef = coefficients([rec], cfg, make_arith("float64"))[:, 0, 0]
    j = feats.names.index("mean(omega01)")
    means = np.array([coef[s:s + WINDOW].mean() for s in starts])
    np.testing.assert_allclose(extract([rec], cfg, hop=hop, card=ideal).x[:40, j], means,
                               rtol=1e-9)
    decision = extract([rec], cfg, card=ideal)
    stops = T.decision_starts(rec.n, cfg)
    np.testing.assert_allclose(decision.x[:, j], [coef[s:s + WINDOW].mean() for s in stops],
                               rtol=1e-9)


def _cases(recs):
    return {"one": _one(recs), "three": _three(recs),
            "mixed": recs["normal"] + recs["imbalance"][:1] + recs["misalignment"][:2]}


@pytest.mark.parametrize("case", ["one", "three", "mixed"])
def test_heldout_windows_never_meet_training_windows(recs, cfg, case):
    """No held-out decision window overlaps a training window, and no training recording
    reaches into a held-out part (the features are causal, the cut makes it certain)."""
    rs = _cases(recs)[case]
    split = T.heldout_split(rs)
    tested = [i for f in split.folds for i, _ in f.test]
    assert sorted(tested) == list(range(len(rs)))           # every recording once
    for fold in split.folds:
        pieces = T.fold_training(rs, fold)
        spans = T.training_starts(pieces, cfg)
        for i, first in fold.test:
            held = T.decision_starts(rs[i].n, cfg)
            held = held[held >= first]
            assert len(held)
            for p, (j, n) in enumerate(fold.train):
                if j != i:
                    continue
                assert pieces[p].n == n <= held.min()
                t = spans[p][:, None]
                assert np.all((t + WINDOW <= held[None, :]) | (held[None, :] + WINDOW <= t))
    assert ("leave-one-recording-out" in split.method) == (case != "one")
    assert ("last third" in split.method) == (case != "three")


def test_heldout_trains_each_fold_without_its_heldout_data(recs, cfg, monkeypatch):
    rs = _cases(recs)["mixed"]
    seen = []
    real = T.train

    def spy(train_recs, *a, **k):
        seen.append([(r.metadata["path"], r.n) for r in train_recs])
        return real(train_recs, *a, **k)

    monkeypatch.setattr(T, "train", spy)
    held = T.heldout(rs, cfg, epochs=2)
    split = T.heldout_split(rs)
    assert held.folds == len(split.folds) == len(seen) == 5 + 1
    for fold, used in zip(split.folds, seen):
        for i, first in fold.test:
            name = rs[i].metadata["path"]
            assert all(n <= max(first, 0) for path, n in used if path == name)
    n_held = sum(int(np.sum(T.decision_starts(rs[i].n, cfg) >= first))
                 for f in split.folds for i, first in f.test)
    assert held.confusion.sum() == len(held.true) == n_held
    assert held.labels == CONDS and 0.0 <= held.accuracy <= 1.0
