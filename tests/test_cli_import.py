"""`rotorfdi import csv`: a generic probe CSV becomes a valid recording; bad mappings are named."""

import shlex
from pathlib import Path

import numpy as np
import pytest

from host.cli import main
from host.recording import read_recording


def _probe_csv(path, fs=5000.0, seconds=2.0, rev_hz=25.0):
    t = np.arange(0, seconds, 1 / fs)
    tach = ((t * rev_hz) % 1 < 0.1) * 5.0
    np.savetxt(path, np.c_[t, 20 * np.cos(2 * np.pi * rev_hz * t),
                           20 * np.sin(2 * np.pi * rev_hz * t), tach],
               delimiter=",", header="t,x,y,tach", comments="")


def test_cli_import_generic_csv_round_trip(tmp_path):
    src, out = tmp_path / "probe.csv", tmp_path / "rec.csv"
    _probe_csv(src)
    assert main(["import", "csv", str(src), "--out", str(out), "--fs-in", "5000",
                 "--map", "y1=2,y2=3,tach=4", "--skip-rows", "1", "--condition", "normal"]) == 0
    rec = read_recording(out)
    assert rec.fs == 200.0 and rec.n == 400 and rec.metadata["condition"] == "normal"
    # one pulse per revolution (rising edges at k/25 s, the first at t = 0 may be missed)
    assert abs(len(rec.keyphasor) - 50) <= 1
    assert np.allclose(np.diff(rec.keyphasor), 1 / 25.0, atol=2 / 5000.0)
    # a 25 Hz, 20 um tone survives the 200 Hz anti-alias filter at full amplitude
    assert abs(np.max(np.abs(rec.y1[50:-50])) - 20.0) < 0.5


def test_cli_import_bad_mapping_is_one_line_exit_1(tmp_path, capsys):
    src = tmp_path / "probe.csv"
    _probe_csv(src)
    assert main(["import", "csv", str(src), "--out", str(tmp_path / "r.csv"), "--fs-in", "5000",
                 "--map", "y1=1,z=2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--map" in err[0] and "probe.csv" in err[0]
    assert not (tmp_path / "r.csv").exists()


def _plain_probe_csv(path, fs=5000.0, seconds=2.0, rev_hz=25.0):
    """Three columns, no header, no time column: y1 (20 um cosine), y2 (10 um sine), tach."""
    t = np.arange(0, seconds, 1 / fs)
    np.savetxt(path, np.c_[20 * np.cos(2 * np.pi * rev_hz * t),
                           10 * np.sin(2 * np.pi * rev_hz * t), ((t * rev_hz) % 1 < 0.1) * 5.0],
               delimiter=",")


def test_readme_import_example_runs_as_written_on_a_plain_three_column_file(tmp_path,
                                                                             monkeypatch):
    """The README's `rotorfdi import csv` line, verbatim, on probes.csv of three columns: the
    columns are counted from 1 on --map and in the metadata, so y1 is the first column (20 um)
    and y2 the second (10 um)."""
    readme = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    line = next(ln for ln in readme.splitlines() if ln.startswith("rotorfdi import csv "))
    argv = shlex.split(line)[1:]
    _plain_probe_csv(tmp_path / argv[2])
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0
    rec = read_recording(tmp_path / argv[argv.index("--out") + 1])
    assert rec.metadata["channels"] == "y1=column 1, y2=column 2, tach=column 3"
    # 25 Hz lies in the pass band (to 0.4 x 200 Hz); the Kaiser design for 60 dB has pass-band
    # ripple delta = 10**(-60/20) = 1e-3, so a peak (the 200 Hz grid samples the 25 Hz peaks
    # exactly) is off by at most delta x amplitude: 0.02 and 0.01 um (measured 3.4e-3, 1.7e-3)
    assert abs(np.max(np.abs(rec.y1[50:-50])) - 20.0) < 0.02
    assert abs(np.max(np.abs(rec.y2[50:-50])) - 10.0) < 0.01
    assert abs(len(rec.keyphasor) - 50) <= 1


@pytest.mark.parametrize("given, meant", [("imbalanse", "imbalance"), ("Normal", "normal"),
                                          ("faulty_bearing", "faulty-bearing")])
def test_cli_import_refuses_a_near_miss_label_naming_the_condition_meant(tmp_path, capsys,
                                                                         given, meant):
    src, out = tmp_path / "probes.csv", tmp_path / "rec.csv"
    _plain_probe_csv(src)
    assert main(["import", "csv", str(src), "--fs-in", "5000", "--map", "y1=1,y2=2",
                 "--condition", given, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"'{given}'" in err[0] and f"did you mean '{meant}'?" in err[0]
    assert not out.exists()


def test_cli_import_new_condition_only_when_asked(tmp_path, capsys):
    src, out = tmp_path / "probes.csv", tmp_path / "rec.csv"
    _plain_probe_csv(src)
    base = ["import", "csv", str(src), "--fs-in", "5000", "--map", "y1=1,y2=2", "--out", str(out)]
    assert main(base + ["--condition", "crack"]) == 2
    assert "--new-condition crack" in capsys.readouterr().err
    assert main(base + ["--new-condition", "Crack"]) == 2          # labels are lowercase
    assert "lowercase" in capsys.readouterr().err and not out.exists()
    assert main(base + ["--new-condition", "normal"]) == 2         # not new
    assert "is a known condition" in capsys.readouterr().err
    assert main(base + ["--new-condition", "crack"]) == 0
    assert read_recording(out).metadata["condition"] == "crack"


def test_cli_import_map_columns_count_from_one(tmp_path, capsys):
    src = tmp_path / "probes.csv"
    _plain_probe_csv(src)
    assert main(["import", "csv", str(src), "--out", str(tmp_path / "r.csv"), "--fs-in", "5000",
                 "--map", "y1=0,y2=1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "counted from 1" in err[0] and "--map" in err[0]
