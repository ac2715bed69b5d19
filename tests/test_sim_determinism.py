"""Restarts: the same seed gives the same file bytes; another seed or restart differs."""

import argparse
import dataclasses as dc

import numpy as np
import pytest

from host.cli import cmd_simulate
from host.errors import RecordingError
from host.recording import read_recording, write_recording
from host.sim import get_rig, protocol_runs, simulate, simulate_protocol


def test_same_seed_gives_identical_file_bytes(tmp_path):
    a = write_recording(simulate("rotor-kit", "looseness", seconds=2.0, seed=7), tmp_path / "a.csv")
    b = write_recording(simulate("rotor-kit", "looseness", seconds=2.0, seed=7), tmp_path / "b.csv")
    assert a.read_bytes() == b.read_bytes()


def test_different_seed_or_restart_gives_different_noise():
    base = simulate("fan", "normal", seconds=2.0, seed=1)
    other_seed = simulate("fan", "normal", seconds=2.0, seed=2)
    other_restart = simulate("fan", "normal", seconds=2.0, seed=1, restart=1)
    for other in (other_seed, other_restart):
        diff = base.y1 - other.y1
        assert np.std(diff) > 0.1
        assert not np.array_equal(base.keyphasor, other.keyphasor)


def test_protocol_writes_one_valid_file_per_condition_and_restart(tmp_path):
    paths = simulate_protocol("fan", tmp_path, restarts=1, seconds=1.0, seed=3)
    assert len(paths) == len(protocol_runs("fan", 1)) == 10
    seen = set()
    for path in paths:
        rec = read_recording(path)
        seen.add((rec.metadata["condition"], int(rec.metadata["restart"])))
        assert rec.metadata["rig"] == "fan" and rec.n == 200 and rec.fs == 200.0
    assert ("faulty-bearing", 1) in seen and len(seen) == 10


def test_unknown_condition_for_rig_is_rejected():
    with pytest.raises(ValueError, match="disturbance"):
        simulate("fan", "disturbance", seconds=1.0)


def test_adc_clipping_is_counted_and_flagged(tmp_path):
    rig = get_rig("rotor-kit")
    small = dc.replace(rig, adc=dc.replace(rig.adc, full_scale_v=0.1))   # +-12.7 um
    rec = simulate(small, "imbalance", seconds=1.0, seed=1)
    assert int(rec.metadata["adc_clipped_y1"]) > 0
    assert rec.y1.max() <= 0.1 / 7.87e-3 + 1e-9
    path = write_recording(rec, tmp_path / "clipped.csv")
    with pytest.raises(RecordingError, match="clipped"):
        read_recording(path, allow_clipped=False)


def run_cli(argv):
    parser = argparse.ArgumentParser()
    cmd_simulate.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.run(args)


def test_cli_writes_a_valid_recording_and_rejects_a_condition_the_rig_lacks(tmp_path, capsys):
    out = tmp_path / "rec.csv"
    assert run_cli(["simulate", "--rig", "rotor-kit", "--condition", "imbalance",
                    "--seconds", "1", "--seed", "3", "--out", str(out)]) == 0
    rec = read_recording(out)
    assert rec.metadata["condition"] == "imbalance" and rec.metadata["seed"] == "3"
    assert capsys.readouterr().out.strip() == str(out)
    assert run_cli(["simulate", "--rig", "fan", "--condition", "disturbance",
                    "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "'disturbance' is not a condition of rig fan" in err and "faulty-bearing" in err
