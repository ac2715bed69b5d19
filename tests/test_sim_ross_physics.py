"""The ROSS physics (host.sim.ross_physics): each fault signature against a closed form or
ROSS's own steady-state solution, and the missing-extra error (docs/simulator-ross.md)."""

import math

import numpy as np
import pytest

pytest.importorskip("ross", reason="the ROSS physics needs the 'ross' extra")

from host.errors import MissingExtra  # noqa: E402
from host.sim import faults, ross_physics, ross_rotor  # noqa: E402
from host.sim.rigs import ROTOR_KIT  # noqa: E402

SECONDS, SETTLE = 3.0, 1.5


def run(condition, severity=1.0, seed=1, draws=faults.NEUTRAL):
    h = 1.0 / ross_physics.INTERNAL_RATE_HZ
    t = (np.arange(round((SETTLE + SECONDS) / h)) - round(SETTLE / h)) * h
    w = np.full_like(t, ROTOR_KIT.speed_rad_s)
    rel, phi = ross_physics.motion(ROTOR_KIT, condition, severity, draws, t, w,
                                   np.random.default_rng(seed))
    keep = t >= 0
    return rel[keep], phi[keep]


def orders(rel, phi, ks):
    """Joint least squares on [1, cos k phi, sin k phi]: DC (2,) and {k: complex (2,)}."""
    cols = [np.ones_like(phi)] + [f(k * phi) for k in ks for f in (np.cos, np.sin)]
    c, *_ = np.linalg.lstsq(np.stack(cols, 1), rel, rcond=None)
    return c[0], {k: c[1 + 2 * i] - 1j * c[2 + 2 * i] for i, k in enumerate(ks)}


def ross_1x(u_kgm):
    """ROSS run_unbalance_response at the disc (um, complex, Re(X e^{i W t}) convention)."""
    ro = ROTOR_KIT.rotor
    kb, cb = tuple(ro.k_bearing), ross_rotor.bearing_damping(ROTOR_KIT.name, ro)
    rotor = ross_rotor.build_rotor(ROTOR_KIT.name, ro, kb, kb, cb, cb)
    resp = rotor.run_unbalance_response(node=ross_rotor.DISC, unbalance_magnitude=abs(u_kgm),
                                        unbalance_phase=np.angle(u_kgm),
                                        frequency=[ROTOR_KIT.speed_rad_s])
    dof = 6 * ross_rotor.DISC
    return np.array([resp.forced_resp[dof, 0], resp.forced_resp[dof + 1, 0]]) * 1e6


# Tolerance on 1X: the ambient force (5 % of the residual unbalance force, broadband) leaves
# < 0.3 um rms at the disc, concentrated at the 30 Hz mode; over 75 revolutions its share in
# the 1X fit is < 0.05 um, and the modal truncation adds < 0.2 %: 1 % of ~20 um covers both.
TOL_1X = 0.01


def test_normal_1x_matches_ross_unbalance_response():
    ro = ROTOR_KIT.rotor
    want = ross_1x(ro.mass_kg * ro.e_residual_m * np.exp(1j * ro.beta_residual_rad))
    _, got = orders(*run("normal"), [1])
    assert np.all(np.abs(got[1] - want) < TOL_1X * np.abs(want)), (got[1], want)


def test_imbalance_1x_is_ross_response_to_the_total_unbalance():
    ro, fa = ROTOR_KIT.rotor, ROTOR_KIT.faults
    u = ro.mass_kg * (ro.e_residual_m * np.exp(1j * ro.beta_residual_rad)
                      + fa.e_added_m * np.exp(1j * fa.beta_added_rad))
    _, got = orders(*run("imbalance"), [1])
    _, normal = orders(*run("normal"), [1])
    want = ross_1x(u)
    assert np.all(np.abs(got[1] - want) < TOL_1X * np.abs(want)), (got[1], want)
    assert np.all(np.abs(got[1]) > 2.0 * np.abs(normal[1]))


def test_misalignment_gives_2x_and_the_static_centreline_shift():
    from host.sim import ross_faults
    fa = ROTOR_KIT.faults
    psi, delta = 0.25 * math.pi, fa.mis_offset_m
    table = ross_faults.misalignment_table(ROTOR_KIT.name, ROTOR_KIT.rotor,
                                           delta * math.cos(psi), delta * math.sin(psi),
                                           fa.mis_k_coupling)
    ro = ROTOR_KIT.rotor
    kb, cb = tuple(ro.k_bearing), ross_rotor.bearing_damping(ROTOR_KIT.name, ro)
    rotor = ross_rotor.build_rotor(ROTOR_KIT.name, ro, kb, kb, cb, cb)
    lat = ross_rotor.lateral_dofs(rotor.ndof)
    force = np.zeros(len(lat))
    force[np.searchsorted(lat, [0, 1])] = table.mean(axis=0)   # coupling node x, y
    static = np.linalg.solve(rotor.K(0.0)[np.ix_(lat, lat)], force)
    want_dc = static[np.searchsorted(lat, [6 * ross_rotor.DISC, 6 * ross_rotor.DISC + 1])] * 1e6
    dc, got = orders(*run("misalignment"), [1, 2])
    dc0, normal = orders(*run("normal"), [1, 2])
    np.testing.assert_allclose(dc - dc0, want_dc, rtol=0.05)
    assert np.all(np.abs(got[2]) > 1.0) and np.all(np.abs(got[2]) > 20 * np.abs(normal[2]))


def test_disturbance_gives_the_wheel_line():
    ratio = ROTOR_KIT.faults.dist_speed_ratio
    _, got = orders(*run("disturbance"), [1, ratio])
    _, normal = orders(*run("normal"), [1, ratio])
    assert np.all(np.abs(got[ratio]) > 10 * np.abs(normal[ratio]))
    assert np.abs(got[ratio][1]) > 2.0


def test_looseness_shifts_the_centreline_and_adds_2x_3x():
    dc, got = orders(*run("looseness"), [1, 2, 3])
    dc0, normal = orders(*run("normal"), [1, 2, 3])
    assert dc[1] - dc0[1] > 1.0
    assert abs(got[2][1]) > 1.0 and abs(got[2][1]) > 20 * abs(normal[2][1])
    assert abs(got[3][1]) > 0.2 and abs(got[3][1]) > 10 * abs(normal[3][1])


def test_faulty_bearing_envelope_peaks_at_bpfo():
    from scipy import signal
    rel, _ = run("faulty-bearing")
    fs = ross_physics.INTERNAL_RATE_HZ
    band = signal.butter(4, [400.0, 1000.0], "bandpass", fs=fs, output="sos")
    env = np.abs(signal.hilbert(signal.sosfilt(band, rel[:, 1])))
    f, p = signal.welch(env - env.mean(), fs=fs, nperseg=int(2 * fs))
    look = (f > 40.0) & (f < 150.0)
    peak = f[look][np.argmax(p[look])]
    bpfo = ROTOR_KIT.bpfo_ratio() * ROTOR_KIT.speed_rad_s / (2 * math.pi)
    assert abs(peak - bpfo) < 1.0, (peak, bpfo)


def test_same_arguments_same_bytes():
    a, b = run("disturbance", seed=4), run("disturbance", seed=4)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    assert run("disturbance", seed=5)[0].tobytes() != a[0].tobytes()


def test_missing_ross_raises_missing_extra(without_ross):
    t = np.arange(10) / ross_physics.INTERNAL_RATE_HZ
    with pytest.raises(MissingExtra, match="'ross' extra"):
        ross_physics.motion(ROTOR_KIT, "normal", 1.0, faults.NEUTRAL, t,
                            np.full_like(t, 157.0), np.random.default_rng(0))
