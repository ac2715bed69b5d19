"""`rotorfdi import csv`: a generic probe CSV becomes a valid recording; bad mappings are named."""

import numpy as np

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
                 "--map", "y1=1,y2=2,tach=3", "--skip-rows", "1", "--condition", "normal"]) == 0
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
