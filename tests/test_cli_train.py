"""CLI: simulate -> train -> evaluate -> tables inspect on a small rotor-kit set, and bad input."""

import json
import re

import numpy as np
import pytest

from firmware_model.loader import load_file
from host.cli import main
from host.paper import PAPER_TABLES
from host.report import confusion_json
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


@pytest.fixture(scope="module")
def r0_tables(kit):
    """CT c3x tables trained on restart 0 of the kit folder."""
    tables = kit / "r0.rfdi"
    assert main(["train", str(kit / "rec"), "--restart", "0", "--epochs", "2",
                 "--out", str(tables)]) == 0
    return tables


def test_cli_evaluate_lists_what_it_scores_and_warns_on_restart_0(kit, r0_tables, capsys):
    capsys.readouterr()
    assert main(["evaluate", "--tables", str(r0_tables), str(kit / "rec")]) == 0
    got = capsys.readouterr()
    assert "scoring 12 recordings:" in got.out
    lines = re.findall(r"^  (\S+) \((\S+), restart (\d)\): (\d+) of (\d+) windows correct, "
                       r"(\d+) undecided$", got.out, re.M)
    assert {(p.rsplit("/", 1)[-1], c, k) for p, c, k, *_ in lines} == \
        {(f"rotor-kit_{c}_r{k}.csv", c, str(k)) for c in CONDITIONS for k in (0, 1)}
    assert sum(int(w) for *_, w, _ in lines) == 24                   # 2 sets of 1.2 s each
    warning = [ln for ln in got.err.splitlines() if "warning" in ln]
    assert len(warning) == 1 and "6 of the 12 recordings are restart 0" in warning[0]
    assert all(f"rotor-kit_{c}_r0.csv" in warning[0] for c in CONDITIONS)
    assert "_r1.csv" not in warning[0]

    assert main(["evaluate", "--tables", str(r0_tables), str(kit / "rec"),
                 "--exclude-restart", "0"]) == 0
    got = capsys.readouterr()
    assert "scoring 6 recordings (6 of restart 0 left out):" in got.out
    names = re.findall(r"^  (\S+) \(", got.out, re.M)
    assert len(names) == 6 and all(n.endswith("_r1.csv") for n in names)
    assert "warning" not in got.err


def test_cli_evaluate_json_says_its_orientation_and_recordings(kit, r0_tables, capsys):
    """rows = true condition for both confusion (counts) and percent; percent recomputed from
    the counts and the undecided windows per condition; the recordings add up."""
    capsys.readouterr()
    assert main(["evaluate", "--tables", str(r0_tables), str(kit / "rec"),
                 "--exclude-restart", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["rows"], out["columns"]) == ("true condition", "result")
    conf = np.array(out["confusion"])
    und = np.array([out["undecided_per_condition"][c] for c in out["labels"]])
    total = conf.sum(axis=1) + und
    # the JSON rounds percentages to 0.01: half a unit of that
    np.testing.assert_allclose(out["percent"], 100 * conf / total[:, None], atol=0.005)
    np.testing.assert_allclose(out["undecided_percent"], 100 * und / total, atol=0.005)
    recs = out["recordings"]
    assert len(recs) == 6 and len(out["excluded"]) == 6 and out["warnings"] == []
    assert sum(r["windows"] for r in recs) == out["windows"] == total.sum()
    assert sum(r["correct"] for r in recs) == np.trace(conf)
    assert out["accuracy"] == pytest.approx(np.trace(conf) / out["windows"])


def test_confusion_json_rows_are_the_true_condition():
    """An asymmetric hand-made confusion: two 'a' windows, one read as 'b'; three 'b' windows,
    one undecided.  Percent of each true condition's windows, by hand."""
    got = confusion_json(["a", "b"], np.array([[1, 1], [0, 2]]), np.array([0, 1]))
    assert got["confusion"] == [[1, 1], [0, 2]]
    np.testing.assert_allclose(got["percent"], [[50.0, 50.0], [0.0, 66.67]])
    np.testing.assert_allclose(got["undecided_percent"], [0.0, 33.33])
    assert (got["rows"], got["columns"]) == ("true condition", "result")


def test_cli_evaluate_names_a_label_the_tables_lack_in_plain_words(kit, r0_tables, tmp_path,
                                                                    capsys):
    rec = tmp_path / "crack.csv"
    text = (kit / "rec" / "rotor-kit_imbalance_r1.csv").read_text(encoding="utf-8")
    rec.write_text(text.replace("# condition: imbalance", "# condition: imbalanse"),
                   encoding="utf-8")
    assert main(["evaluate", "--tables", str(r0_tables), str(rec)]) == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and "%|" not in ln]
    assert len(err) == 1 and "crack.csv" in err[0] and "field 'condition'" in err[0]
    assert "'imbalanse' is not one of the tables' classes: did you mean 'imbalance'?" in err[0]
    assert "np.str_" not in err[0]


def _relabelled(kit, folder, old, new):
    """The restart-0 recordings copied into ``folder``, ``old``'s label written as ``new``."""
    folder.mkdir()
    for src in sorted((kit / "rec").glob("*_r0.csv")):
        text = src.read_text(encoding="utf-8")
        (folder / src.name).write_text(text.replace(f"# condition: {old}\n",
                                                    f"# condition: {new}\n"), encoding="utf-8")
    return folder


def test_cli_train_refuses_a_near_miss_label_unless_named_new(kit, tmp_path, capsys):
    folder = _relabelled(kit, tmp_path / "rec", "imbalance", "imbalanse")
    out = tmp_path / "t.rfdi"
    assert main(["train", str(folder), "--epochs", "2", "--out", str(out)]) == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and "%|" not in ln]
    assert len(err) == 1 and "rotor-kit_imbalance_r0.csv: field 'condition'" in err[0]
    assert "did you mean 'imbalance'?" in err[0] and not out.exists()
    assert main(["train", str(folder), "--epochs", "2", "--out", str(out),
                 "--new-condition", "imbalanse"]) == 0
    assert "imbalanse" in load_file(out).network.labels


def test_cli_train_window_in_seconds_is_the_window_in_samples(kit, tmp_path):
    """--window-s 1.28 at 200 Hz is 256 samples (1.28 x 200): the same tables as --window 256."""
    a, b = tmp_path / "s.rfdi", tmp_path / "n.rfdi"
    common = [str(kit / "rec"), "--restart", "0", "--epochs", "2"]
    assert main(["train", *common, "--window-s", "1.28", "--out", str(a)]) == 0
    assert main(["train", *common, "--window", "256", "--out", str(b)]) == 0
    assert load_file(a).config.window == 256
    assert a.read_bytes() == b.read_bytes()


def test_cli_train_window_s_must_be_whole_samples(kit, tmp_path, capsys):
    assert main(["train", str(kit / "rec"), "--restart", "0", "--window-s", "1.234",
                 "--out", str(tmp_path / "t.rfdi")]) == 2
    err = capsys.readouterr().err
    assert "--window-s 1.234 is 246.8 samples at 200 Hz: not a whole number" in err


# ---- per-variable fixed point (--format fixed32 / fixed24 / fixed16) -------------------------

def _io_y1_max(kit) -> float:
    """max |io.y1| over the restart-0 recordings: the ADC codes scaled, numpy."""
    from firmware_model.adc import AdcConfig, adc_codes
    from host.cli.inputs import read_recordings
    adc = AdcConfig()
    return max(float(np.abs(adc_codes(r.y1, adc).codes * adc.um_per_code).max())
               for r in read_recordings([str(kit / "rec")], restart=0, quiet=True))


def test_cli_train_fixed32_exports_a_format_per_variable(kit, capsys):
    import math

    from firmware_model.tables import fixed_words
    tables = kit / "f32.rfdi"
    assert main(["train", str(kit / "rec"), "--restart", "0", "--model", "ct", "--format",
                 "fixed32", "--out", str(tables), "--epochs", "3"]) == 0
    out = capsys.readouterr().out
    t = load_file(tables)
    working = fixed_words(t.number_format)
    by_name = {f.name: f for f in t.var_formats}
    # io.y1: m = ceil(log2 max) + 1 sign + 3 guard (the default) integer bits of 32, max |x|
    # numpy's
    top = _io_y1_max(kit)
    m = math.ceil(math.log2(top)) + 4
    assert (by_name["io.y1"].q.word, by_name["io.y1"].q.frac) == (32, 32 - m)
    assert by_name["io.y1"].max_abs == top
    # the registers: 64 bits with the largest variable's integer and guard bits
    big = max(f.max_abs for f in t.var_formats)
    assert (working.word, working.int_bits) == (64, math.ceil(math.log2(big)) + 4)
    normalised = [f for f in t.var_formats if f.normalised]
    assert normalised and all(f.q.word == 32 for f in t.var_formats)
    assert f"{len(t.var_formats) - len(normalised)} variables in 32-bit Q formats with 3 guard " \
        "bits" in out
    assert f"{len(normalised)} variables normalised (a 32-bit mantissa with its own exponent)" \
        in out
    for f in normalised:          # one sign, more dynamic range than 32 - 3 bits
        assert re.search(rf"^  {re.escape(f.name)}: \d+\.\d bits of dynamic range, more than "
                         r"32 - 3 guard bits: (block floating point|a reciprocal)$", out, re.M), \
            f.name


def test_cli_train_fixed16_with_too_many_guard_bits_names_the_variable(kit, tmp_path, capsys):
    import math
    out = tmp_path / "f16.rfdi"
    assert main(["train", str(kit / "rec"), "--restart", "0", "--format", "fixed16",
                 "--guard", "12", "--out", str(out), "--epochs", "3"]) == 1
    err = capsys.readouterr().err.strip()
    top = _io_y1_max(kit)
    assert err == (f"rotorfdi train: error: io.y1: max |x| {top:.6g} needs "
                   f"{math.ceil(math.log2(top)) + 13} integer bits with 12 guard bits, more "
                   "than a 16-bit word")
    assert not out.exists()
    assert main(["train", str(kit / "rec"), "--format", "fixed32", "--guard", "31",
                 "--out", str(out)]) == 2
    assert "--guard must be 0..30 for 32-bit words, got 31" in capsys.readouterr().err
