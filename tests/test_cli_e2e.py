"""End-to-end CLI through subprocesses: demo --quick, paper --json per rig and model, bad input.

Every bad input must give exit 1 (bad input) or 2 (usage) with one line on stderr and no
Python traceback.
"""

import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "host.cli"]


def rotorfdi(*args, cwd=None):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          timeout=900)


def test_e2e_demo_quick_writes_plots_and_tables(tmp_path):
    out = tmp_path / "demo"
    r = rotorfdi("demo", "--quick", "--out", out)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "c3x firmware decisions equal to float64" in r.stdout
    for name in ("orbits", "coefficients_ct", "di_ct", "di_dt", "confusion_ct", "confusion_dt",
                 "cycles_ct", "cycles_dt"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert (out / "tables_ct_c3x.rfdi").read_bytes()[:4] == b"RFDI"


@pytest.mark.parametrize("rig, model", [("rotor-kit", "ct"), ("rotor-kit", "dt"),
                                        ("fan", "ct"), ("fan", "dt")])
def test_e2e_paper_json_structure(rig, model):
    r = rotorfdi("paper", "--rig", rig, "--model", model, "--restarts", "1", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)           # exactly one JSON object on stdout
    n = 6 if rig == "rotor-kit" else 5
    assert len(out["labels"]) == n and len(out["confusion"]) == n
    assert (out["rows"], out["columns"]) == ("true condition", "result")
    for row in out["confusion"]:                               # % of each true condition
        assert abs(sum(row) - 100.0) < 0.5
    assert 0 <= out["accuracy"] <= 1 and 0 <= out["agreement_with_float64"] <= 1
    assert out["paper_accuracy"] in (0.97, 0.99, 0.984, 1.0)
    assert (out["table1_agreement"] is not None) == (rig == "rotor-kit" and model == "ct")


def test_e2e_paper_accuracy_is_a_measurement_the_features_change_it():
    """The accuracy is counted from the decisions: whole sets (a multiple of 1/60 for six
    conditions x ten sets), the mean of the confusion's diagonal, and it moves with the
    features (the paper's alone lose the imbalance at constant speed: docs/results.md)."""
    out = {}
    for extra in ((), ("--paper-features",)):
        r = rotorfdi("paper", "--rig", "rotor-kit", "--model", "ct", "--restarts", "1",
                     "--seed", "1", "--json", *extra)
        assert r.returncode == 0, r.stderr[-2000:]
        out[extra] = json.loads(r.stdout)
    per_set = 1 / 60                     # one decision of 6 conditions x 10 sets
    for o in out.values():
        assert round(o["accuracy"] / per_set) * per_set == pytest.approx(o["accuracy"])
        diag = [o["confusion"][i][i] for i in range(len(o["labels"]))]
        assert sum(diag) / len(diag) / 100 == pytest.approx(o["accuracy"])
    assert out[()]["accuracy"] > out[("--paper-features",)]["accuracy"] + 0.05


@pytest.mark.parametrize("args, code", [
    (["simulate", "--rig", "windmill", "--condition", "normal", "--out", "x.csv"], 2),
    (["simulate", "--rig", "fan", "--condition", "wobble", "--out", "x.csv"], 2),
    (["run", "--tables", "missing.rfdi", "missing.csv"], 1),
    (["evaluate", "--tables", "missing.rfdi", "."], 1),
    (["train", "nope/", "--out", "t.rfdi"], 1),
    (["train", ".", "--format", "q99.99", "--out", "t.rfdi"], 1),
    (["tables", "inspect", "README.md"], 1),
    (["import", "csv", "nope.csv", "--out", "r.csv", "--fs-in", "100", "--map", "y1=1,y2=2"], 1),
    (["bench", "everything"], 2),
])
def test_e2e_bad_input_is_one_line_without_traceback(tmp_path, args, code):
    (tmp_path / "README.md").write_text("not a tables image\n")
    (tmp_path / "rec.csv").write_text("# rotorfdi-recording: 1\n")
    r = rotorfdi(*args, cwd=tmp_path)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "%|" not in ln]   # no bars
    assert len(lines) == 1 or code == 2, r.stderr     # argparse prints usage + one error line
    assert "error" in lines[-1]


def test_e2e_recording_at_another_rate_than_the_tables_is_refused(tmp_path):
    sim = rotorfdi("simulate", "--rig", "rotor-kit", "--all-conditions", "--restarts", "0",
                   "--seconds", "4.5", "--out", tmp_path / "rec")
    assert sim.returncode == 0, sim.stderr
    tr = rotorfdi("train", tmp_path / "rec", "--model", "dt", "--epochs", "2",
                  "--out", tmp_path / "dt.rfdi")
    assert tr.returncode == 0, tr.stderr[-2000:]
    slow = rotorfdi("simulate", "--rig", "rotor-kit", "--condition", "normal", "--rate", "100",
                    "--seconds", "4", "--out", tmp_path / "slow.csv")
    assert slow.returncode == 0, slow.stderr
    for cmd in (["run", "--tables", tmp_path / "dt.rfdi"],
                ["evaluate", "--tables", tmp_path / "dt.rfdi"]):
        r = rotorfdi(*cmd, tmp_path / "slow.csv")
        lines = [ln for ln in r.stderr.splitlines() if ln.strip() and "%|" not in ln]
        assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert "slow.csv" in lines[0] and "sample rate" in lines[0]


def test_e2e_bench_formats_json_is_one_object_with_ratios():
    r = rotorfdi("bench", "formats", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    res = out["results"]
    assert {"float64", "c3x", "q8.24", "ieee32"} <= set(res)
    assert res["c3x"]["compiled"] > 1e6                   # compiled C3x ops/s, measured
    assert res["c3x"]["ratio_to_float64"]["batch"] == pytest.approx(
        res["c3x"]["batch"] / res["float64"]["batch"])
