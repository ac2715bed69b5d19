"""Undecided windows (firmware_model.undecided): no valid shaft angle for features that need it,
a probe clipped at an ADC rail for most of a window, or a flat probe gives ``undecided`` with the
reason -- never a class computed from zeros -- on both engines, in ``rotorfdi run`` and in
``rotorfdi evaluate``."""

import json
from dataclasses import replace

import numpy as np
import pytest

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.adc import AdcConfig
from firmware_model.loader import load_tables
from firmware_model.program import Firmware
from firmware_model.tables import FeatureSelection, InputScaling
from firmware_model.target import Target, TargetConfig
from firmware_model.undecided import (
    UNDECIDED,
    UNDECIDED_LABEL,
    angle_free_features,
    flat_features,
    needs_keyphasor,
    reason_text,
)
from host import cli
from host.evaluate import confusion_matrix, decision_counts, evaluate
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import write_recording
from host.report import confusion_text, percent_table
from host.sim import simulate
from host.train import export, train

CONDITIONS = ("normal", "imbalance", "misalignment")
SETTLE = 0.5


@pytest.fixture(scope="module")
def tables():
    """Small trained CT tables (c3x), window 100: DI picks features that need the angle."""
    recs = [simulate("rotor-kit", c, seconds=4.0, seed=8) for c in CONDITIONS]
    t = load_tables(export(train(recs, default_config("ct", window=100), seed=0, epochs=2),
                           "c3x"))
    assert needs_keyphasor(t.config, t.selection.indices)
    return t


@pytest.fixture(scope="module")
def rec():
    return simulate("rotor-kit", "imbalance", seconds=3.5, seed=9, restart=1)


def _no_pulses(rec):
    return replace(rec, keyphasor=rec.keyphasor[:0], metadata=dict(rec.metadata))


def _run(tables, recs, engine="interp", **kw):
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE, engine=engine, **kw))
    assert target.boot(tables).loaded
    return target.run(recs)


def _n_windows(rec, tables):
    return (rec.n - int(SETTLE * rec.fs)) // tables.config.window


# ---- the layout: which features need the angle ------------------------------------------

@pytest.mark.parametrize("model, lags, orders, signal", [
    ("ct", False, False, False), ("ct", False, True, False), ("ct", False, True, True),
    ("dt", False, True, True), ("dt", True, True, True), ("dt", True, False, False)])
def test_angle_free_features_are_the_probe_lanes(model, lags, orders, signal):
    """The chip's index rule names exactly mean/std of y1, y2 in the host's feature order."""
    cfg = default_config(model, forcing_lags=lags, orders=orders, signal=signal)
    names = feature_names(model, lags, orders, signal)
    free = {names[i] for i in angle_free_features(cfg)}
    assert free == ({"mean(y1)", "std(y1)", "mean(y2)", "std(y2)"} if signal else set())
    flat = flat_features(cfg)
    assert (flat is None) == (not signal)
    if signal:
        assert [names[i] for i in flat] == ["std(y1)", "std(y2)"]
    everything = range(len(names))
    assert needs_keyphasor(cfg, everything)
    assert needs_keyphasor(cfg, sorted(angle_free_features(cfg))) is False


def test_reason_text_names_every_reason_and_a_clip_is_not_also_flat():
    assert reason_text(0) is None
    assert reason_text(1) == "keyphasor lost"
    assert reason_text(1 | 4) == "keyphasor lost; probe y2 clipped"
    assert reason_text(2 | 8) == "probe y1 clipped"           # stuck at the rail: clipped
    assert reason_text(8 | 16) == "probe y1 flat; probe y2 flat"


# ---- the firmware ---------------------------------------------------------------------------

def test_no_pulses_is_undecided_on_every_window_on_both_engines(tables, rec):
    """Without pulses every window is undecided (keyphasor lost) with the flag set; the same
    signal with its pulses gets a class in every window; counting and compiled agree record for
    record and cycle for cycle."""
    blind = _no_pulses(rec)
    want = _run(tables, [blind], engine="counting")
    got = _run(tables, [blind], engine="interp")
    assert got.windows == want.windows and got.kernels == want.kernels
    assert got.events == want.events and got.isr == want.isr
    assert len(got.windows) == _n_windows(rec, tables) > 0
    for w in got.windows:
        assert (w.decision, w.label, w.reason) == (UNDECIDED, UNDECIDED_LABEL, "keyphasor lost")
        assert w.keyphasor_lost and not w.alarm
    ev = got.events
    assert ev["keyphasor_invalid_samples"] == rec.n
    assert ev.get("keyphasor_lost_samples", 0) == 0 and ev.get("keyphasor_dropouts", 0) == 0

    seen = _run(tables, [rec])
    assert len(seen.windows) == len(got.windows)
    for w in seen.windows:
        assert w.label in tables.network.labels and w.reason is None
        assert not w.keyphasor_lost and w.decision != UNDECIDED
    # the few samples before the third pulse (all inside the settling time)
    assert 0 < seen.events["keyphasor_invalid_samples"] < int(SETTLE * rec.fs)


def test_a_batch_of_blind_and_seeing_streams_decides_each_as_alone(tables, rec):
    blind = _no_pulses(rec)
    both = _run(tables, [blind, rec])
    for i, alone in enumerate(_run(tables, [r]) for r in (blind, rec)):
        mine = [replace(w, stream=0, cycles=0) for w in both.windows if w.stream == i]
        assert mine == [replace(w, cycles=0) for w in alone.windows]


def test_a_selection_without_the_angle_decides_without_pulses(rec, tmp_path):
    """mean/std of y1, y2 need no keyphasor: the blind recording is decided (and flagged)."""
    cfg = default_config("ct", window=100)
    names = feature_names("ct", False, True, True)
    idx = tuple(sorted(i for i in angle_free_features(cfg) if names[i].startswith("std")))
    net = _net(len(idx))
    image = export_tables(net, config=cfg, selection=FeatureSelection(
        idx, tuple(names[i] for i in idx)), scaling=InputScaling(np.zeros(2), np.ones(2) / 30),
        number_format="c3x")
    trace = _run(load_tables(image), [_no_pulses(rec)])
    assert trace.windows and all(w.keyphasor_lost for w in trace.windows)
    assert all(w.decision != UNDECIDED and w.reason is None for w in trace.windows)


def _net(n):
    rng = np.random.default_rng(1)
    return SonfinNetwork(mf_input=np.repeat(np.arange(n), 2), mf_centre=rng.normal(size=2 * n),
                         mf_width=np.full(2 * n, 2.0),
                         rule_mf=np.array([[2 * j + i for j in range(n)] for i in range(2)]),
                         consequent=rng.normal(size=(2, 2, 1 + n)),
                         term_mask=np.ones((2, 2, n), dtype=bool), labels=("normal", "imbalance"))


def test_a_probe_at_the_rail_for_most_of_a_window_is_undecided(tables, rec):
    """y1 pushed past the top of the ADC range for most samples: 'probe y1 clipped' in every
    window, on both engines; the ideal front end has no rail and decides."""
    top = AdcConfig().code_range[1] * AdcConfig().um_per_code      # ~1270 um
    clipped = replace(rec, y1=rec.y1 + top + 25.0)
    want = _run(tables, [clipped], engine="counting")
    got = _run(tables, [clipped])
    assert got.windows == want.windows and got.kernels == want.kernels
    assert got.events["adc_clipped"] > rec.n // 2
    assert {(w.label, w.reason) for w in got.windows} == {(UNDECIDED_LABEL, "probe y1 clipped")}
    ideal = _run(tables, [clipped], frontend="ideal")
    assert all(w.reason is None for w in ideal.windows)


def test_a_flat_probe_is_undecided(tables, rec):
    """A dead probe (y2 constant: one ADC code) gives 'probe y2 flat'; the ideal front end too."""
    dead = replace(rec, y2=np.full(rec.n, 3.0))
    for frontend in ("hardware", "ideal"):
        trace = _run(tables, [dead], engine="counting" if frontend == "ideal" else "interp",
                     frontend=frontend)
        assert {(w.label, w.reason) for w in trace.windows} == \
            {(UNDECIDED_LABEL, "probe y2 flat")}, frontend


def test_undecided_windows_neither_grow_nor_break_the_alarm_run(tables):
    """Alarm latch 2: fault, undecided, fault latches (the undecided window is skipped); fault,
    normal, fault does not; undecided windows alone never latch."""
    cfg = replace(tables.config, alarm_latch=2)
    fault = tables.network.labels.index("imbalance")

    def alarms(decisions):
        fw = Firmware(cfg, fmt="c3x", batch=1, settle=0, tables=tables)
        fw._charge = lambda *a, **k: 0
        out = []
        for d in decisions:
            fw._decide(np.array([d]))
            out.append(bool(fw.alarm[0]))
        return out

    assert alarms([fault, UNDECIDED, fault]) == [False, False, True]
    assert alarms([fault, 0, fault]) == [False, False, False]
    assert alarms([UNDECIDED] * 5) == [False] * 5


def test_the_decision_and_rails_work_is_priced(tables, rec):
    """The rule's compares and counters are charged: the rails count per sample after settling,
    and the decision kernel's mix includes the reason word."""
    trace = _run(tables, [rec])
    n = rec.n - int(SETTLE * rec.fs)
    assert trace.kernels["rails"].calls == n
    assert {"AND", "NEGI", "OR", "CMPF"} <= set(trace.mnemonics)
    assert "rails" not in _run(tables, [rec], frontend="ideal").kernels


# ---- the command line -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def files(tables, rec, tmp_path_factory):
    d = tmp_path_factory.mktemp("undecided")
    (d / "tables.rfdi").write_bytes(export_tables(
        tables.network, config=tables.config, selection=tables.selection,
        scaling=tables.scaling, number_format="c3x"))
    return d, d / "tables.rfdi", write_recording(_no_pulses(rec), d / "blind.csv"), \
        write_recording(rec, d / "seeing.csv")


def test_run_json_and_log_carry_class_undecided_and_the_reason(files, capsys):
    d, tables, blind, seeing = files
    log = d / "log.jsonl"
    code = cli.main(["run", "--tables", str(tables), str(blind), str(seeing), "--settle",
                     str(SETTLE), "--json", "--out", str(log)])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    mine = [x for x in s["decisions"] if x["recording"] == str(blind)]
    assert mine and all((x["class"], x["reason"], x["keyphasor_lost"])
                        == ("undecided", "keyphasor lost", True) for x in mine)
    other = [x for x in s["decisions"] if x["recording"] == str(seeing)]
    assert all(x["class"] != "undecided" and x["reason"] is None for x in other)
    assert s["undecided"]["per_recording"] == {str(blind): len(mine), str(seeing): 0}
    assert s["undecided"]["windows"] == len(mine)
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert {(x["class"], x["reason"], x["keyphasor_lost"]) for x in lines
            if x["recording"] == str(blind)} == {("undecided", "keyphasor lost", True)}
    assert any(f["flag"] == "keyphasor_never_valid" for f in s["input_flags"])


def test_run_text_shows_undecided_with_its_reason(files, capsys):
    _, tables, blind, _ = files
    assert cli.main(["run", "--tables", str(tables), str(blind), "--settle", str(SETTLE),
                     "--check"]) == 0
    out = capsys.readouterr().out
    rows = [x for x in out.splitlines() if f"{blind}  window" in x]
    assert rows and all(x.endswith("undecided (keyphasor lost)") for x in rows)
    assert f"undecided windows: {blind} {len(rows)} of {len(rows)}" in out
    assert "agreement with float64: 1.0000" in out


# ---- the host evaluation ----------------------------------------------------------------------

def test_evaluate_counts_undecided_apart_and_as_not_correct(tables, rec, files, capsys):
    blind = _no_pulses(rec)
    ev = evaluate(tables, [blind, rec])
    mine = ev.recording == 0
    assert set(ev.predicted[mine]) == {UNDECIDED_LABEL}
    assert set(ev.reasons[mine]) == {"keyphasor lost"}
    assert UNDECIDED_LABEL not in set(ev.predicted[~mine])
    k = tables.network.labels.index("imbalance")
    assert ev.undecided.tolist() == [int(mine.sum()) if i == k else 0
                                     for i in range(len(ev.labels))]
    assert ev.confusion.sum() == int((~mine).sum())
    right = int(np.sum(ev.predicted[~mine] == ev.true[~mine]))
    assert ev.accuracy == pytest.approx(right / len(ev.true))

    _, path, csv_blind, _ = files
    assert cli.main(["evaluate", "--tables", str(path), str(csv_blind), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["undecided"] == s["windows"] > 0 and s["accuracy"] == 0.0
    assert s["undecided_per_condition"]["imbalance"] == s["windows"]
    assert np.sum(s["confusion"]) == 0
    assert cli.main(["evaluate", "--tables", str(path), str(csv_blind)]) == 0
    out = capsys.readouterr().out
    assert "undecided (not correct)" in out and "\nundecided " in out


def test_reports_keep_undecided_out_of_the_classes():
    labels = ("normal", "imbalance")
    conf, und = decision_counts(["normal", "imbalance", "imbalance", "imbalance"],
                                ["normal", UNDECIDED_LABEL, "imbalance", "normal"], labels)
    assert conf.tolist() == [[1, 0], [1, 1]] and und.tolist() == [0, 1]
    pct = percent_table(conf, und)
    assert pct.shape == (3, 2) and np.allclose(pct.sum(axis=0), 100.0)
    assert pct[2].tolist() == pytest.approx([0.0, 100.0 / 3])
    text = confusion_text(labels, pct)
    assert "undecided" in text.splitlines()[-2]
    assert "average rate of correct inference: 66.7%" in text     # (100 + 33.3) / 2
    with pytest.raises(ValueError, match="undecided"):
        confusion_matrix(["normal"], [UNDECIDED_LABEL], labels)
