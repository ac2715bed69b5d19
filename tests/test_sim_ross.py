"""Independent check: the simulator against ROSS (finite elements), pinned and live.

The pinned table tests/data/ross_jeffcott.json was produced by tests/data/ross_jeffcott.py
(ROSS 2.3.0). Where ``ross`` is importable the kit is also rebuilt live and must reproduce the
pinned numbers; the pinned comparison always runs.
"""

import dataclasses as dc
import json
from pathlib import Path

import numpy as np
import pytest
from test_sim_dynamics import free_decay_poles, one_x, quiet

from host.sim import protocol, rigs

DATA = Path(__file__).parent / "data"
PINNED = json.loads((DATA / "ross_jeffcott.json").read_text())


def simulator_numbers(rig, unbalance_kgm):
    """Natural frequencies, damping ratios (free decay) and the complex 1X (m) at the disc."""
    poles = sorted(free_decay_poles(rig))
    ro = dc.replace(rig.rotor, e_residual_m=unbalance_kgm / rig.rotor.mass_kg,
                    beta_residual_rad=0.0)
    rec = protocol.simulate(dc.replace(rig, rotor=ro), "normal", seconds=4.0, seed=2,
                            profile=protocol.SpeedProfile(wander=False))
    (y1, y2), _ = one_x(rec)
    return poles, np.array([y1, y2]) * 1e-6


def pinned_1x(entry):
    return np.array(entry["unbalance_1x_m"]) * np.exp(
        1j * np.array(entry["unbalance_1x_phase_rad"]))


@pytest.mark.parametrize("name", ["rotor-kit", "fan"])
def test_simulator_matches_pinned_ross_within_2_percent(name):
    entry = PINNED["rigs"][name]
    rig = quiet(rigs.get_rig(name))
    inputs = entry["inputs"]
    assert (inputs["mass_kg"] == rig.rotor.mass_kg
            and inputs["k_bearing"] == list(rig.rotor.k_bearing))
    assert inputs["damping"] == list(rig.rotor.damping)
    assert abs(inputs["k_shaft"] / rig.rotor.k_shaft - 1) < 1e-12
    poles, resp = simulator_numbers(rig, inputs["unbalance_kgm"])
    np.testing.assert_allclose([w for w, _ in poles], entry["wn_rad_s"], rtol=0.02)
    np.testing.assert_allclose([xi for _, xi in poles], entry["damping_ratio"], rtol=0.02)
    want = pinned_1x(entry)
    assert np.all(np.abs(resp - want) / np.abs(want) < 0.02), (resp, want)


def test_pinned_ross_table_is_well_formed():
    entry = PINNED["rigs"]["rotor-kit"]
    assert PINNED["provenance"]["tool"] == "ross-rotordynamics"
    assert entry["wn_rad_s"][0] < entry["wn_rad_s"][1]


def test_live_ross_reproduces_pinned_table_when_installed():
    """Skipped, visibly, where ROSS is not installed (`pip install ross-rotordynamics`)."""
    entry = PINNED["rigs"]["rotor-kit"]
    rs = pytest.importorskip("ross", reason="ROSS (ross-rotordynamics) is not installed")
    import sys
    sys.path.insert(0, str(DATA))
    from ross_jeffcott import build_rotor
    rotor, mid = build_rotor(rs, rigs.get_rig("rotor-kit"))
    modal = rotor.run_modal(speed=0.0, num_modes=12, sparse=False)
    np.testing.assert_allclose(modal.wn[:2], entry["wn_rad_s"], rtol=1e-6)
    resp = rotor.run_unbalance_response(node=mid,
                                        unbalance_magnitude=entry["inputs"]["unbalance_kgm"],
                                        unbalance_phase=0.0,
                                        frequency=[entry["inputs"]["speed_rad_s"]])
    got = resp.forced_resp[6 * mid:6 * mid + 2, 0]
    np.testing.assert_allclose(got, pinned_1x(entry), rtol=1e-6)
