"""``rotorfdi run``: JSON summary, the JSON-lines log, --check, bad tables and usage errors."""

import json
from dataclasses import replace

import numpy as np
import pytest

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.tables import FeatureSelection, InputScaling
from host import cli
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import write_recording
from host.sim import simulate

LABELS = ("normal", "imbalance")


def _tables(path, fmt="c3x"):
    cfg = default_config(window=32)
    idx = (0, 8)
    rng = np.random.default_rng(1)
    cons = rng.normal(size=(2, 2, 3))
    mask = np.ones((2, 2, 2), dtype=bool)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=cons, term_mask=mask, labels=LABELS)
    sel = FeatureSelection(idx, tuple(feature_names("ct")[i] for i in idx))
    image = export_tables(net, config=replace(cfg, alarm_latch=2), selection=sel,
                          scaling=InputScaling(np.array([150.0, 0.2]), np.array([0.1, 10.0])),
                          number_format=fmt)
    path.write_bytes(image)
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    recs = []
    for i, cond in enumerate(("normal", "imbalance")):
        recs.append(write_recording(simulate("rotor-kit", cond, seconds=1.0, seed=i),
                                    d / f"{cond}.csv"))
    return d, _tables(d / "tables.bin"), recs


def _run(argv, capsys):
    code = cli.main(["run", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_json_summary_has_the_issue_fields(files, capsys):
    d, tables, recs = files
    code, out, _ = _run(["--tables", str(tables), *map(str, recs), "--settle", "0.5",
                         "--json", "--check", "--out", str(d / "log.jsonl")], capsys)
    assert code == 0
    s = json.loads(out)
    assert s["windows"] == 2 * 3 and len(s["decisions"]) == 6
    assert {"t", "class", "scores"} <= set(s["decisions"][0])
    assert {"isr_worst", "isr_mean", "budget", "load_percent", "per_kernel"} <= set(s["cycles"])
    assert s["cycles"]["budget"] == 150_000 and s["overruns"] == 0
    assert {"ram0_words", "ram1_words", "external_words"} <= set(s["memory"])
    assert 0.0 <= s["agreement_with_float64"] <= 1.0
    lines = (d / "log.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[0])["recording"] == str(recs[0])
    assert not (d / "log.jsonl.part").exists()


def test_text_report_and_pushed_rate(files, capsys):
    _, tables, recs = files
    code, out, _ = _run(["--tables", str(tables), str(recs[0]), "--settle", "0.5",
                         "--format", "float64", "--rate", "20000", "--clock", "40"], capsys)
    assert code == 0
    assert "budget 1000 cycles" in out and "overruns 0" not in out
    assert "chain" in out and "memory words: RAM0" in out
    assert "DEGRADED *: timing_study" in out      # 200 Hz samples replayed at 20 kHz: said so


def test_bad_tables_exit_1_with_one_line(files, capsys):
    d, tables, recs = files
    bad = d / "bad.bin"
    raw = bytearray(tables.read_bytes())
    raw[20] ^= 0x01
    bad.write_bytes(bytes(raw))
    code, out, err = _run(["--tables", str(bad), str(recs[0])], capsys)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and str(bad) in err


def test_usage_error_exit_2(files, capsys):
    _, tables, recs = files
    code, _, err = _run(["--tables", str(tables), str(recs[0]), "--wait-states", "9"], capsys)
    assert code == 2 and "wait-states" in err
