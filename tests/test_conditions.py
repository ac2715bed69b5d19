"""Condition labels (host.conditions) as `rotorfdi simulate` applies them: the rig's conditions
as written, a near-miss answered with the name meant, no far-fetched suggestion."""

import pytest

from host.cli import main
from host.conditions import DATASET_CONDITIONS, check_condition, known_conditions
from host.sim.rigs import CONDITIONS


@pytest.mark.parametrize("rig, given, meant", [("rotor-kit", "Normal", "normal"),
                                               ("fan", "misalignement", "misalignment"),
                                               ("rotor-kit", "bearing", "faulty-bearing")])
def test_simulate_near_miss_is_a_usage_error_naming_the_condition_meant(tmp_path, capsys, rig,
                                                                        given, meant):
    out = tmp_path / "x.csv"
    assert main(["simulate", "--rig", rig, "--condition", given, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"'{given}' is not a condition of rig {rig}" in err[0]
    assert f"did you mean '{meant}'?" in err[0] and not out.exists()


def test_simulate_fan_has_no_disturbance_and_suggests_nothing_unrelated(tmp_path, capsys):
    """'disturbance' is 0.60 similar to 'imbalance' (difflib), below the 0.65 cut-off."""
    assert main(["simulate", "--rig", "fan", "--condition", "disturbance",
                 "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "'disturbance' is not a condition of rig fan" in err and "did you mean" not in err


def test_known_conditions_are_the_simulators_and_new_ones_need_naming():
    assert known_conditions() == CONDITIONS + tuple(DATASET_CONDITIONS)
    assert check_condition("inner-race") == "inner-race"       # a data set's own class
    assert check_condition("looseness") == "looseness"
    with pytest.raises(ValueError, match="--new-condition crack"):
        check_condition("crack")
    assert check_condition("crack", new=["crack"]) == "crack"
    with pytest.raises(ValueError, match="lowercase"):
        check_condition("Crack", new=["Crack"])
