"""Linear dynamics of the simulator against the closed-form Jeffcott model (eqs. 19-29)."""

import dataclasses as dc
import math

import numpy as np
import pytest

from host.sim import faults, protocol, rigs, rotor, sensors

NO_VARIATION = {"speed": 0.0, "stiffness": 0.0, "damping": 0.0, "severity": 0.0, "angle": 0.0}


def quiet(rig):
    """The rig with ideal sensors (no noise, runout, ADC) and no run-to-run variation."""
    probe = dc.replace(rig.probe, noise_um_rms=0.0, runout_um=(0.0, 0.0, 0.0), kp_jitter_s=0.0)
    return dc.replace(rig, probe=probe, adc=dc.replace(rig.adc, bits=0),
                      variation=NO_VARIATION)


def closed_form(rot, axis):
    """w0 = sqrt(K'/M), K' = K/(1 + K/(2 K_b)), xi = d/(2 sqrt(K' M)), written out here."""
    k_eff = rot.k_shaft / (1.0 + rot.k_shaft / (2.0 * rot.k_bearing[axis]))
    return (math.sqrt(k_eff / rot.mass_kg),
            rot.damping[axis] / (2.0 * math.sqrt(k_eff * rot.mass_kg)))


def free_decay_poles(rig, fs=200.0, seconds=3.0):
    """Displace the standing disc, integrate, AA-sample at fs, fit AR(2) poles per axis."""
    p = faults.build_params(rig, "normal", 0.0, faults.NEUTRAL)
    p[rotor.ECC] = p[rotor.FBP] = 0.0     # free: no unbalance, no blade-pass force
    decim = round(rig.internal_rate_hz / fs)
    h = 1.0 / (fs * decim)
    n = round(seconds * fs) * decim
    y_eq = faults.static_equilibrium(rig)
    s0 = np.array([50e-6, y_eq[1] + 30e-6, 0.0, 0.0, 0.0, 0.0])
    setup = rotor.ModelSetup(p=p, w_ref=np.zeros(n + 1), gate=np.ones(n + 1),
                             kick_phi=np.zeros(0), kick_ns=np.zeros(0), s0=s0, h=h)
    states, _ = rotor.integrate(setup)
    y = sensors.aa_decimate(states[:-1, :2] - np.array(y_eq), decim, 1.0 / h)
    out = []
    for axis in range(2):
        x = y[40:-40, axis]           # skip the FIR edge transients
        a = np.linalg.lstsq(np.c_[x[1:-1], x[:-2]], x[2:], rcond=None)[0]
        z = np.roots([1.0, -a[0], -a[1]])[0]
        s = np.log(z) * fs
        out.append((abs(s), -s.real / abs(s)))
    return out


@pytest.mark.parametrize("name", ["rotor-kit", "fan"])
def test_free_decay_natural_frequency_and_damping_match_closed_form(name):
    rig = quiet(rigs.get_rig(name))
    for axis, (w_sim, xi_sim) in enumerate(free_decay_poles(rig)):
        w_cf, xi_cf = closed_form(rig.rotor, axis)
        assert abs(w_sim / w_cf - 1) < 0.01, (axis, w_sim, w_cf)
        assert abs(xi_sim / xi_cf - 1) < 0.01, (axis, xi_sim, xi_cf)


def one_x(rec):
    """Complex 1X of y1, y2 referred to the keyphasor: y = Re(Y e^{i phi})."""
    t, kp = rec.t, rec.keyphasor
    inside = (t >= kp[0]) & (t < kp[-1])
    k = np.searchsorted(kp, t[inside], side="right") - 1
    phi = 2 * np.pi * (k + (t[inside] - kp[k]) / (kp[k + 1] - kp[k]))
    basis = np.c_[np.cos(phi), -np.sin(phi), np.ones_like(phi)]
    out = []
    for y in (rec.y1, rec.y2):
        c = np.linalg.lstsq(basis, y[inside], rcond=None)[0]
        out.append(complex(c[0], c[1]))
    return out, 2 * np.pi / np.mean(np.diff(kp))


@pytest.mark.parametrize("name", ["rotor-kit", "fan"])
def test_steady_unbalance_response_matches_closed_form_within_2_percent(name):
    rig = quiet(rigs.get_rig(name))
    rec = protocol.simulate(rig, "imbalance", seconds=4.0, seed=5,
                            profile=protocol.SpeedProfile(wander=False))
    (y1, y2), omega = one_x(rec)
    fa, ro = rig.faults, rig.rotor
    ecc = ro.e_residual_m * np.exp(1j * ro.beta_residual_rad) \
        + fa.e_added_m * np.exp(1j * fa.beta_added_rad)
    for axis, got, rot90 in ((0, y1, 1.0), (1, y2, -1j)):
        w0, xi = closed_form(ro, axis)
        r = omega / w0
        want = 1e6 * ecc * r * r / (1 - r * r + 2j * xi * r) * rot90
        assert abs(got - want) / abs(want) < 0.02, (axis, got, want)
        assert abs(abs(got) / abs(want) - 1) < 0.02


def test_rig_closed_form_helpers_agree_with_eqs_19_to_29():
    for rig in rigs.RIGS.values():
        for axis in range(2):
            w0, xi = closed_form(rig.rotor, axis)
            assert math.isclose(rigs.natural_frequency(rig.rotor, axis), w0, rel_tol=1e-12)
            assert math.isclose(rigs.damping_ratio(rig.rotor, axis), xi, rel_tol=1e-12)
            r = rig.speed_rad_s / w0
            want = 1e-5 * r * r / (1 - r * r + 2j * xi * r)
            amp, lag = rigs.unbalance_response(rig.rotor, axis, rig.speed_rad_s, 1e-5)
            assert math.isclose(amp, abs(want), rel_tol=1e-12)
            assert math.isclose(lag, -np.angle(want), rel_tol=1e-12)


def kp_speed_rpm(rec):
    return 60.0 / np.diff(rec.keyphasor)


def test_ramp_up_and_coast_down_profiles_follow_the_motor_model():
    ramp = protocol.simulate("rotor-kit", "normal", seconds=8.0, seed=1,
                             profile=protocol.SpeedProfile(kind="ramp", ramp_s=6.0))
    rpm = kp_speed_rpm(ramp)
    assert 550 < rpm[0] < 700 and 1450 < rpm[-1] < 1550 and np.all(np.diff(rpm) > -5)
    coast = protocol.simulate("rotor-kit", "normal", seconds=4.0, seed=1,
                              profile=protocol.SpeedProfile(kind="coast"))
    rpm = kp_speed_rpm(coast)
    # viscous loss only: w(t) = w0 exp(-c_v t / I_p)
    rig = rigs.get_rig("rotor-kit")
    tau = rig.rotor.ip_kgm2 / rig.motor.c_viscous
    t_mid = 0.5 * (coast.keyphasor[1:] + coast.keyphasor[:-1])
    model = rpm[0] * np.exp(-(t_mid - t_mid[0]) / tau)
    np.testing.assert_allclose(rpm, model, rtol=0.01)


def test_gravity_sag_settles_at_g_over_k2():
    rig = quiet(rigs.get_rig("rotor-kit"))
    p = faults.build_params(rig, "normal", 0.0, faults.NEUTRAL)
    n = 40_000
    setup = rotor.ModelSetup(p=p, w_ref=np.zeros(n + 1), gate=np.ones(n + 1),
                             kick_phi=np.zeros(0), kick_ns=np.zeros(0), s0=np.zeros(6),
                             h=1e-4)
    states, _ = rotor.integrate(setup)
    k2 = rig.rotor.k_shaft / (1 + rig.rotor.k_shaft / (2 * rig.rotor.k_bearing[1]))
    sag = -rig.rotor.mass_kg * rig.rotor.gravity / k2
    assert abs(states[-1, 1] / sag - 1) < 1e-6 and abs(states[-1, 0]) < 1e-12
    assert math.isclose(faults.static_equilibrium(rig)[1], sag, rel_tol=1e-12)
