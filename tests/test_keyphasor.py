"""Keyphasor kernel: angle and speed from pulse times, per format.

A 25 Hz shaft with its pulse at angle 0 sampled at 200 Hz: between pulses the extrapolated phase
must equal the true angle since the mark.  Bounds: float64 -- the period is the difference of
exact-ish times (error ~1e-15 s), so phi is exact to ~1e-12 rad; c3x -- recip and the products
truncate to 24-bit mantissas, relative error <= ~6 * 2**-23 in omega, so phi (<= 2 pi) is within
2 pi * 6 * 2**-23 = 4.5e-6 rad plus the since accumulation (8 additions of T, each truncating
< 2**-23 relative -> 8 * 2**-23 * 0.04 s * omega = 2.4e-6 rad): 1e-5 rad.
"""

import math

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.keyphasor import keyphasor_run

FS = 200.0


def _pulses(freq, seconds, fs=FS, phase0=0.3, accel=0.0):
    """Per-sample (pulse, delta) and the true angle at each sample for a shaft of given speed."""
    t = np.arange(int(seconds * fs)) / fs
    angle = 2 * math.pi * (freq * t + 0.5 * accel * t**2) + phase0
    turns = np.floor(angle / (2 * math.pi))
    pulse = np.diff(turns, prepend=turns[0]) > 0
    # time of the crossing: solve the angle = 2 pi * turns within the interval (linear is exact at
    # constant speed; with accel the quadratic is solved exactly)
    delta = np.zeros_like(t)
    for k in np.flatnonzero(pulse):
        target = 2 * math.pi * turns[k] - phase0
        a, b, c = math.pi * accel, 2 * math.pi * freq, -target
        tp = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a) if accel else -c / b
        delta[k] = t[k] - tp
    since_mark = np.mod(angle, 2 * math.pi)
    return pulse, delta, since_mark


@pytest.mark.parametrize("fmt, tol", [("float64", 1e-9), ("c3x", 1e-5), ("ieee32", 1e-5)])
def test_keyphasor_constant_speed_phase_and_speed(fmt, tol):
    pulse, delta, true_phi = _pulses(25.0, 2.0)
    out = keyphasor_run(pulse, delta, fs=FS, ar=make_arith(fmt))
    ok = out["valid"]
    assert ok.sum() > 0.8 * len(ok)
    assert np.max(np.abs(out["phi"][ok] - true_phi[ok])) < tol
    assert np.max(np.abs(out["dphi"][ok] / (2 * math.pi * 25.0) - 1)) < tol
    assert not out["lost"].any()


def test_keyphasor_ramp_tracks_acceleration():
    pulse, delta, true_phi = _pulses(20.0, 3.0, accel=4.0)   # 4 Hz/s run-up
    out = keyphasor_run(pulse, delta, fs=FS, ar=make_arith("float64"))
    ok = out["valid"]
    # domega is the finite difference of per-revolution mean speeds: exact for a linear ramp
    assert np.allclose(out["ddphi"][ok], 2 * math.pi * 4.0, rtol=1e-6)
    # phase: quadratic extrapolation from the last mark with the speed of the last period,
    # which lags the instantaneous speed by accel * period / 2 -> error <= 2 pi accel period^2/2
    assert np.max(np.abs(out["phi"][ok] - true_phi[ok])) < 2 * math.pi * 4.0 * 0.05**2


def test_keyphasor_dropout_is_flagged():
    pulse, delta, _ = _pulses(25.0, 2.0)
    pulse[200:240] = False
    out = keyphasor_run(pulse, delta, fs=FS, ar=make_arith("float64"))
    assert out["lost"][215:240].all() and not out["lost"][:200].any()


def test_keyphasor_batch_equals_scalar_streams():
    a, da, _ = _pulses(25.0, 0.5)
    b, db, _ = _pulses(22.0, 0.5, phase0=1.0)
    ar = make_arith("c3x")
    both = keyphasor_run(np.stack([a, b], 1), np.stack([da, db], 1), fs=FS, ar=ar)
    one = keyphasor_run(b, db, fs=FS, ar=make_arith("c3x"))
    np.testing.assert_array_equal(both["phi"][:, 1], one["phi"])


def test_keyphasor_bad_delta_is_named():
    with pytest.raises(ValueError, match="delta"):
        keyphasor_run(np.array([True]), np.array([0.01]), fs=FS, ar=make_arith("float64"))


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
@pytest.mark.parametrize("at", [0.25, 0.5, 0.7])
def test_keyphasor_spurious_pulse_is_ignored_and_counted(fmt, at):
    """An extra edge sooner than 3/4 of a revolution after the last pulse (here 0.25, 0.5, 0.7 of
    it) changes nothing: every output equals the clean run's bit for bit; the glitch counter
    says one."""
    from dsp.keyphasor import keyphasor_init, keyphasor_step
    ar = make_arith(fmt)
    pulse, delta, _ = _pulses(25.0, 2.0)
    k0 = np.flatnonzero(pulse)[10]                     # the 11th pulse, 8 samples per turn
    bad_p, bad_d = pulse.copy(), delta.copy()
    k = k0 + int(at * FS / 25.0)                       # a sample `at` of a turn later
    bad_p[k], bad_d[k] = True, 0.25 / FS
    runs = []
    for p_seq, d_seq in ((pulse, delta), (bad_p, bad_d)):
        st, outs = keyphasor_init(ar=ar), []
        for p, d in zip(p_seq, d_seq):
            st, *out = keyphasor_step(st, bool(p), ar.encode(d), fs=FS, ar=ar)
            outs.append([ar.to_float(v) if i < 3 else bool(v) for i, v in enumerate(out)])
        runs.append((outs, float(ar.decode(st.glitches))))
    (clean, g0), (spurious, g1) = runs
    assert clean == spurious and (g0, g1) == (0.0, 1.0)


def test_keyphasor_run_up_from_rest_rejects_no_pulse():
    """From rest at constant acceleration the period ratio after the third pulse is >= 0.84:
    above the 3/4 glitch threshold, so a run-up loses no pulse."""
    from dsp.keyphasor import keyphasor_init, keyphasor_step
    ar = make_arith("c3x")
    pulse, delta, _ = _pulses(0.0, 8.0, phase0=1e-9, accel=6.0)     # 0 -> 48 Hz in 8 s
    assert pulse.sum() > 150
    st = keyphasor_init(ar=ar)
    for p, d in zip(pulse, delta):
        st = keyphasor_step(st, bool(p), ar.encode(d), fs=FS, ar=ar)[0]
    assert float(ar.decode(st.glitches)) == 0.0


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
def test_keyphasor_first_pulse_gives_no_speed(fmt):
    """A pulse in the first sample: the time since power-up is not a period, so the speed stays
    0 until the second pulse and then is the shaft's (25 Hz, to the constant-speed test's
    1e-5); the bogus 2 pi / (T - delta) was 6.7e4 rad/s, 400 times the shaft's speed."""
    pulse, delta, _ = _pulses(25.0, 0.5, phase0=2 * math.pi - 0.1)   # mark 4 ms after t = 0
    first, second = np.flatnonzero(pulse)[:2]
    assert first == 1
    out = keyphasor_run(pulse, delta, fs=FS, ar=make_arith(fmt))
    assert np.all(out["dphi"][:second] == 0.0)
    assert np.max(np.abs(out["dphi"][second:] / (2 * math.pi * 25.0) - 1)) < 1e-5


@pytest.mark.parametrize("delta0", [1.0 / FS - 1e-5, 1e-5], ids=["after-t-1", "before-t0"])
def test_keyphasor_first_pulse_saturates_no_fixed_register(delta0):
    """A first pulse 10 us after the sample before t0 (or 10 us before t0): the time since
    power-up, T - delta = 10 us, is no period; its reciprocals (2 pi / 10 us = 6.3e5, above
    Q19.45's 2.6e5, and domega's 1 / span**2) are taken of 1 s instead, and so is the span's
    last period until the second pulse (domega' = (2 pi / T)(2 / T) = 5e5 on the samples
    between the first two pulses), so the fixed run counts no overflow; the
    speed is 0 until the second pulse and the shaft's from the fourth (the third is the first
    period between two of its marks, and domega takes one more: it differences two periods),
    to the float formats' 1e-5 (Q19.45 rounds at 2**-45 relative)."""
    pulse, delta, _ = _pulses(25.0, 0.5)
    pulse[0], delta[0] = True, delta0                   # an edge before the shaft's first mark
    ar = make_arith("q19.45")
    out = keyphasor_run(pulse, delta, fs=FS, ar=ar)
    second, fourth = np.flatnonzero(pulse)[[1, 3]]
    assert ar.events["overflow"] == 0
    assert np.all(out["dphi"][:second] == 0.0)
    assert np.max(np.abs(out["dphi"][fourth:] / (2 * math.pi * 25.0) - 1)) < 1e-5


@pytest.mark.parametrize("fmt", ["float64", "c3x"])
def test_half_angle_toggles_once_per_accepted_pulse(fmt):
    """The ½X angle (dsp.keyphasor.half_angle) is phi/2 + pi (accepted pulses mod 2): the
    oracle counts the pulses with numpy; a spurious edge (a glitch the keyphasor ignores) does
    not toggle it; compiled (compiled_chain.keyphasor_run) and stepped give the same bits."""
    from dsp.keyphasor import half_angle, keyphasor_init, keyphasor_step
    from dsp.trace.compiled_chain import keyphasor_run as compiled_run
    ar = make_arith(fmt)
    pulse, delta, _ = _pulses(25.0, 2.0)
    bad = pulse.copy()
    k = np.flatnonzero(pulse)[10] + 3                    # a glitch 3/8 of a turn later
    bad[k] = True
    st, parity, halves, phis = keyphasor_init(ar=ar), ar.encode(0.0), [], []
    for p, d in zip(bad, delta):
        since = st.since
        st, phi, *_ = keyphasor_step(st, bool(p), ar.encode(d), fs=FS, ar=ar)
        parity, h = half_angle(parity, since, st.since, phi, ar=ar)
        halves.append(float(ar.to_float(h)))
        phis.append(float(ar.to_float(phi)))
    turns = np.cumsum(pulse) % 2                       # the clean pulses: the glitch is not one
    want = np.asarray(phis) / 2 + math.pi * turns
    np.testing.assert_allclose(halves, want, rtol=0, atol=4 * np.pi * 2.0 ** -22)
    np.testing.assert_array_equal(compiled_run(bad, delta, fs=FS, ar=ar, half=True)["half"],
                                  halves)
