"""CLI: simulate -> train -> evaluate -> tables inspect on a small rotor-kit set, and bad input."""

import json
import re

import numpy as np
import pytest

from firmware_model.loader import load_file
from host.cli import main
from host.paper import PAPER_TABLES
from host.sim.rigs import CONDITIONS


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    out = tmp_path_factory.mktemp("kit")
    assert main(["simulate", "--rig", "rotor-kit", "--all-conditions", "--restarts", "1",
                 "--seconds", "4.5", "--seed", "5", "--out", str(out / "rec")]) == 0
    return out


def test_cli_train_then_evaluate_json(kit, capsys):
    tables = kit / "ct.rfdi"
    assert main(["train", str(kit / "rec"), "--restart", "0", "--model", "ct", "--format", "c3x",
                 "--out", str(tables), "--epochs", "3"]) == 0
    loaded = load_file(tables)
    assert loaded.number_format == "c3x" and loaded.network.labels[0] == "normal"
    capsys.readouterr()
    assert main(["evaluate", "--tables", str(tables), str(kit / "rec"), "--restart", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    conf = np.array(out["confusion"])
    assert conf.shape == (6, 6) and conf.sum() == out["windows"] == 12   # 2.5 s: two 1.2 s sets
    assert 0.0 <= out["accuracy"] <= 1.0


def test_cli_train_report_counts_windows_per_recording_and_holds_out(kit, tmp_path, capsys):
    """Two restarts per condition: 64 windows from each recording, and a leave-one-recording-out
    held-out accuracy with its plot (no training-set confusion any more)."""
    report = tmp_path / "rep"
    report.mkdir()
    (report / "confusion_training.png").write_bytes(b"stale")
    assert main(["train", str(kit / "rec"), "--out", str(tmp_path / "t.rfdi"), "--epochs", "2",
                 "--report", str(report)]) == 0
    out = capsys.readouterr().out
    counts = re.findall(r"^\s+(\d+) windows from (\S+) \((\S+)\)$", out, re.M)
    assert len(counts) == 12 and {n for n, _, _ in counts} == {"64"}
    assert {p.rsplit("/", 1)[-1] for _, p, _ in counts} == \
        {f"rotor-kit_{c}_r{k}.csv" for c in CONDITIONS for k in (0, 1)}
    assert re.search(r"^held-out accuracy: \d+\.\d% \(\d+ of 24 decision windows\)$", out, re.M)
    assert "held-out method: leave-one-recording-out" in out
    assert re.search(r"^result \\ condition +normal +disturbance", out, re.M)
    assert (report / "confusion_heldout.png").exists()
    assert not (report / "confusion_training.png").exists()
    text = (report / "heldout.txt").read_text(encoding="utf-8")
    assert "held-out accuracy" in text and "rotor-kit_normal_r1.csv: " in text


def test_cli_train_report_says_when_it_cannot_hold_out(kit, tmp_path, capsys):
    """One 4.5 s recording per condition: its first two thirds hold no 240-sample training
    window after settling, so the report says the held-out accuracy was not computed."""
    assert main(["train", str(kit / "rec"), "--restart", "0", "--out", str(tmp_path / "t.rfdi"),
                 "--epochs", "2", "--report", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert len(re.findall(r"^ +128 windows from ", out, re.M)) == 6
    assert "held-out accuracy: not computed (" in out
    assert not (tmp_path / "rep" / "confusion_heldout.png").exists()


def test_cli_train_missing_input_is_one_line_exit_1(tmp_path, capsys):
    assert main(["train", str(tmp_path / "nope"), "--out", str(tmp_path / "t.rfdi")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "no such file" in err[0]
    assert not (tmp_path / "t.rfdi").exists()


def test_cli_train_without_faults_is_refused(kit, tmp_path, capsys):
    only_normal = kit / "rec" / "rotor-kit_normal_r0.csv"
    assert main(["train", str(only_normal), "--out", str(tmp_path / "t.rfdi")]) == 1
    assert "needs 'normal' and at least one fault" in capsys.readouterr().err
    assert not (tmp_path / "t.rfdi").exists()


@pytest.mark.parametrize("key", sorted(PAPER_TABLES))
def test_paper_tables_are_consistent_percentages(key):
    """Each printed table's columns sum to 100 % and its diagonal mean is the printed average."""
    labels, table, average = PAPER_TABLES[key]
    t = np.array(table, dtype=float)
    assert t.shape == (len(labels), len(labels))
    np.testing.assert_allclose(t.sum(axis=0), 100.0)
    assert abs(np.mean(np.diag(t)) - average) < 0.05
