"""--variation plant: the bounds of each draw, the installation per seed, the probe's DC gap and
sensitivity, and the 1X of normal running across restarts against the closed form (eqs. 24-25).
"""

import cmath
import dataclasses as dc
import math

import numpy as np
import pytest
from test_sim_dynamics import one_x, quiet

from host.sim import faults, protocol, rigs, sensors

KIT = rigs.get_rig("rotor-kit")


def plant_draws(n=4000):
    rng = np.random.default_rng(7)
    return [faults.draw_restart(KIT, rng, "plant") for _ in range(n)]


@pytest.mark.parametrize("field, lo, hi", [
    ("speed", 0.98, 1.02), ("damping", 0.90, 1.10), ("severity", 0.5, 1.0),
    ("residual_scale", 0.70, 1.30), ("residual_phase", 0.0, 2 * math.pi)])
def test_plant_draws_fill_their_uniform_bounds(field, lo, hi):
    """Every draw inside the bounds, and the bounds reached (4000 uniform draws come within
    0.5 % of the width of each end with probability 1 - 2e-9)."""
    x = np.array([getattr(d, field) for d in plant_draws()])
    width = hi - lo
    assert x.min() >= lo and x.max() <= hi
    assert x.min() < lo + 0.005 * width and x.max() > hi - 0.005 * width


def test_plant_stiffness_draws_per_direction():
    k = np.array([d.stiffness for d in plant_draws()])
    assert k.min() >= 0.95 and k.max() <= 1.05 and k.max() - k.min() > 0.099
    assert abs(np.corrcoef(k.T)[0, 1]) < 0.1          # horizontal and vertical independent


def test_paper_variation_keeps_the_residual_unbalance():
    rng = np.random.default_rng(3)
    d = faults.draw_restart(KIT, rng, "paper")
    assert (d.residual_scale, d.residual_phase) == (1.0, 0.0)
    with pytest.raises(ValueError, match="variation"):
        faults.draw_restart(KIT, rng, "plants")


def test_installation_is_one_per_seed_within_bounds():
    a = sensors.draw_installation(4, 0, "plant")
    assert a == sensors.draw_installation(4, 0, "plant")
    assert a != sensors.draw_installation(5, 0, "plant")
    assert sensors.draw_installation(4, 0, "paper") is sensors.AS_BUILT
    many = [sensors.draw_installation(s, 0, "plant") for s in range(300)]
    gaps = np.array([m.gap_um for m in many])
    sens = np.array([m.sensitivity for m in many])
    assert gaps.min() >= 200 and gaps.max() <= 1000 and gaps.max() - gaps.min() > 780
    assert sens.min() >= 0.97 and sens.max() <= 1.03


def test_adc_reports_the_installed_gap_and_sensitivity():
    """Recorded = f (y + g) to within half an ADC step (0.31 um at 12 bits, +-10 V, 7.87 V/mm)."""
    y = np.random.default_rng(1).uniform(-100, 100, (500, 2))
    inst = sensors.Installation(sensitivity=(1.02, 0.975), gap_um=(310.0, 940.0))
    out, clipped = sensors.adc_convert(y, KIT.probe, KIT.adc, inst)
    want = np.array(inst.sensitivity) * (y + np.array(inst.gap_um))
    half_lsb_um = 0.5 * 20.0 / 2**12 / (KIT.probe.sensitivity_v_per_mm * 1e-3)
    assert np.abs(out - want).max() <= half_lsb_um * (1 + 1e-9)
    assert not clipped.any()


def test_plant_recordings_share_the_seed_installation():
    """Two conditions and restarts of one seed carry the same gap; the mean of a normal record
    is that gap times the sensitivity (the 1X averages out to < 0.3 um over 50 revolutions)."""
    recs = [protocol.simulate(KIT, c, seconds=2.0, seed=9, restart=r, variation="plant")
            for c, r in (("normal", 0), ("normal", 3), ("imbalance", 1))]
    inst = sensors.draw_installation(9, 0, "plant")
    assert len({r.metadata["installed_probe_gap_um"] for r in recs}) == 1
    for y, g, f in zip((recs[0].y1, recs[0].y2), inst.gap_um, inst.sensitivity):
        assert abs(y.mean() - f * g) < 1.0, (y.mean(), f * g)


def test_plant_normal_1x_across_restarts_matches_the_closed_form():
    """Quiet sensors: each restart's normal 1X (both probes) equals eq. (24)-(25) for that
    restart's residual unbalance, speed, stiffness and damping within 3 % (the simulator meets
    the closed form to 2 % in test_sim_dynamics, where it is built; the draw here adds no
    approximation); and across restarts the
    amplitude and phase spread as the +-30 % / uniform phase draw says, which the paper
    variation does not."""
    rig = quiet(KIT)
    amps, phases = [], []
    for restart in range(6):
        rec = protocol.simulate(rig, "normal", seconds=4.0, seed=11, restart=restart,
                                variation="plant",
                                profile=protocol.SpeedProfile(wander=False))
        (y1, y2), _ = one_x(rec)
        ss = np.random.SeedSequence([11, 0, 0, restart])
        d = faults.draw_restart(rig, np.random.default_rng(ss.spawn(3)[0]), "plant")
        ro = rig.rotor
        kb = tuple(k * s for k, s in zip(ro.k_bearing, d.stiffness))
        ro_d = dc.replace(ro, k_bearing=kb, damping=tuple(c * d.damping for c in ro.damping))
        e = ro.e_residual_m * d.residual_scale * 1e6
        for axis, y in enumerate((y1, y2)):
            amp, _ = rigs.unbalance_response(ro_d, axis, rig.speed_rad_s * d.speed, e)
            assert abs(abs(y) / amp - 1) < 0.03, (restart, axis, abs(y), amp)
        amps.append(abs(y1))
        phases.append(cmath.phase(y1))
    assert max(amps) / min(amps) > 1.2
    spread = np.angle(np.exp(1j * (np.array(phases) - phases[0])))
    assert np.ptp(spread) > 1.5
