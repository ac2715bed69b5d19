"""The c3x firmware decides as the float64 firmware on the paper protocol (issue 6).

For each rig and model case: train on the protocol's training records (restart 0), export c3x
tables, replay (hardware front end: 12-bit ADC codes and the timer-1 pulse latch) the five recall restarts (10 sets per record: 300 sets on the kit's six
conditions, 250 on the fan's five) through the firmware model in c3x
and in float64 (the same tables, re-encoded), and compare the decisions window by window.

Asserted: identical decisions on >= 99.9 % of the windows of all runs together, and every
disagreement a near-tie: its float64 score margin (best score minus the score of the class c3x
chose) is at most twice the largest |c3x - float64| score difference of that run's agreeing
windows -- a decision can only flip where the margin is within the perturbation single
precision actually puts on the scores, so a larger margin would be a wiring or format bug,
not rounding.
"""

import numpy as np
import pytest

from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S
from host.paper import paper_config, protocol_recordings
from host.train import export, train

RUNS = [("rotor-kit", "ct"), ("rotor-kit", "dt"), ("fan", "ct"), ("fan", "dt")]


def _replay(tables, recs, fmt):
    target = Target(TargetConfig(fmt=fmt, settle_s=SETTLE_S))          # ADC, timer latch
    target.boot(tables)
    return {(w.stream, w.window): w for w in target.run(recs).windows}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for rig, model in RUNS:
        training, recall = protocol_recordings(rig, seed=1, restarts=5)
        tables = load_tables(export(train(training, paper_config(model), seed=1), "c3x"))
        out[(rig, model)] = (_replay(tables, recall, "c3x"), _replay(tables, recall, "float64"),
                             10 * len(recall))
    return out


def test_c3x_decisions_equal_float64_on_the_paper_protocol(runs):
    total, disagreements = 0, []
    for (rig, model), (c3x, f64, sets) in runs.items():
        assert c3x.keys() == f64.keys() and len(c3x) == sets      # 10 sets per record
        agree = [k for k in c3x if c3x[k].decision == f64[k].decision]
        noise = max(np.max(np.abs(np.subtract(c3x[k].scores, f64[k].scores))) for k in agree)
        for k in c3x.keys() - set(agree):
            f = np.asarray(f64[k].scores)
            disagreements.append((rig, model, k, float(f.max() - f[c3x[k].decision]), noise))
        total += len(c3x)
    for rig, model, key, margin, noise in disagreements:
        print(f"{rig} {model} window {key}: float64 margin {margin:.3g}, score noise {noise:.3g}")
        assert margin <= 2 * noise, (rig, model, key, margin, noise)
    assert len(disagreements) <= 0.001 * total, disagreements
