"""``rotorfdi simulate`` refuses an option its mode does not use (exit 2, one line naming both
options) instead of dropping it: ``--restarts`` belongs to ``--all-conditions``; ``--restart``,
``--severity`` and ``--profile`` to a single file (``--condition``)."""

from __future__ import annotations

import pytest

from host import cli
from host.recording import read_recording

SINGLE = ["simulate", "--rig", "rotor-kit", "--condition", "normal", "--seconds", "1"]
SET = ["simulate", "--rig", "rotor-kit", "--all-conditions", "--restarts", "0", "--seconds", "1"]


@pytest.mark.parametrize("base, option, value, mode, where", [
    (SINGLE, "--restarts", "6", "--condition", "--all-conditions"),
    (SET, "--restart", "2", "--all-conditions", "--condition"),
    (SET, "--severity", "0.5", "--all-conditions", "--condition"),
    (SET, "--profile", "ramp", "--all-conditions", "--condition"),
])
def test_an_option_the_mode_does_not_use_is_refused(tmp_path, capsys, base, option, value,
                                                    mode, where):
    out = tmp_path / "out"
    code = cli.main([*base, option, value, "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2
    assert err == [f"rotorfdi simulate: error: {option} is not used with {mode} (only with "
                   f"{where})"]
    assert not out.exists()


def test_a_default_value_given_explicitly_is_refused_too(tmp_path, capsys):
    """``--restarts 5`` is the default's value, but given with --condition it is still a
    mistake."""
    assert cli.main([*SINGLE, "--restarts", "5", "--out", str(tmp_path / "r.csv")]) == 2
    assert "--restarts is not used with --condition" in capsys.readouterr().err


def test_each_mode_still_takes_its_own_options(tmp_path, capsys):
    one = tmp_path / "one.csv"
    assert cli.main([*SINGLE, "--restart", "2", "--severity", "0.5", "--profile", "ramp",
                     "--out", str(one)]) == 0
    meta = read_recording(one).metadata
    assert (meta["restart"], meta["severity"], meta["speed_profile"]) == ("2", "0.5", "ramp")
    assert cli.main([*SET, "--out", str(tmp_path / "set")]) == 0
    assert all(p.name.endswith("_r0.csv") for p in (tmp_path / "set").iterdir())
    assert "error" not in capsys.readouterr().err


def test_variation_plant_reaches_the_file(tmp_path, capsys):
    """--variation plant writes a recording that says so and carries the installed DC gap."""
    out = tmp_path / "p.csv"
    assert cli.main([*SINGLE, "--variation", "plant", "--out", str(out)]) == 0
    rec = read_recording(out)
    gaps = [float(g) for g in rec.metadata["installed_probe_gap_um"].split()]
    assert rec.metadata["variation"] == "plant"
    assert all(200 <= g <= 1000 for g in gaps)
    assert abs(rec.y1.mean() - gaps[0]) < 0.05 * gaps[0]       # sensitivity is within 3 %


def test_ross_physics_without_ross_names_the_extra(tmp_path, capsys, without_ross):
    """Where ROSS cannot be imported, one line names the extra and nothing is written."""
    out = tmp_path / "r.csv"
    code = cli.main([*SINGLE, "--physics", "ross", "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 1 and not out.exists()
    assert len(err) == 1 and "'ross' extra" in err[0] and "pip install" in err[0], err


def test_ross_physics_refuses_a_speed_profile(tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = cli.main([*SINGLE, "--physics", "ross", "--profile", "ramp", "--out", str(out)])
    assert code == 1 and not out.exists()
    assert "constant speed only" in capsys.readouterr().err
