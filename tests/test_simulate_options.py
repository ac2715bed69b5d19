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
