"""CLI: simulate -> train -> evaluate -> tables inspect on a small rotor-kit set, and bad input."""

import json

import numpy as np
import pytest

from firmware_model.loader import load_file
from host.cli import main
from host.paper import PAPER_TABLES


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
