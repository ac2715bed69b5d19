"""Timer 0 period rounding per clock grade; the photo-switch latch read from timer 1."""

import numpy as np
import pytest

from dsp.arith import make_arith
from dsp.keyphasor import keyphasor_init, keyphasor_step
from firmware_model.timer import capture_pulses, timer0_setup
from host.features import keyphasor_inputs
from host.sim import simulate


@pytest.mark.parametrize("clock, period", [(40, 50_000), (50, 62_500), (60, 75_000)])
def test_period_for_200_hz_per_grade(clock, period):
    # docs/reference/c3x.md §7.6: f_timer = f(H1)/2 = CLKIN/4; period = f_timer / 200
    s = timer0_setup(200.0, clock)
    assert (s.period, s.rate_achieved, s.budget_cycles) == (period, 200.0, 2 * period)


def test_rate_that_does_not_divide_reports_the_achieved_rate():
    s = timer0_setup(199.0, 60)                      # 15e6 / 199 = 75376.88 -> 75377
    assert s.period == 75_377
    assert s.rate_achieved == pytest.approx(15e6 / 75_377) and s.rate_achieved != 199.0


@pytest.mark.parametrize("rate, clock", [(0.0, 60), (40e6, 60), (200.0, 33)])
def test_impossible_setups_are_refused(rate, clock):
    with pytest.raises(ValueError):
        timer0_setup(rate, clock)


def test_latch_is_pulse_time_plus_latency_truncated_to_ticks():
    s = timer0_setup(200.0, 60)
    times = np.array([0.0123456, 0.0521111])
    cap = capture_pulses(times, t0=0.0, n=20, setup=s, fs=200.0, latency_cycles=8)
    rows = np.flatnonzero(cap.pulse)
    assert rows.tolist() == [3, 11]
    measured = cap.ticks[rows] * s.tick_s                       # sample instant - latch
    truth = rows / 200.0 - times
    err = truth - measured - 8 / s.f_h1                         # latency shortens delta
    assert np.all((err > -s.tick_s) & (err <= 1e-12))


def test_latency_can_push_a_pulse_into_the_next_sample():
    s = timer0_setup(200.0, 60)
    tp = 0.005 - 2 / s.f_h1                                     # 2 cycles before TINT0
    cap = capture_pulses([tp], t0=0.0, n=5, setup=s, fs=200.0, latency_cycles=6)
    assert np.flatnonzero(cap.pulse).tolist() == [2]


def test_ideal_capture_is_the_recording_convention():
    rec = simulate("rotor-kit", "normal", seconds=0.5, seed=2)
    cap = capture_pulses(rec.keyphasor, t0=rec.t0, n=rec.n, setup=timer0_setup(200.0, 60),
                         fs=rec.fs, latency_cycles=0, ideal=True)
    pulse, delta = keyphasor_inputs(rec)
    assert np.array_equal(cap.pulse, pulse) and np.array_equal(cap.delta, delta)


def test_speed_from_timer_counts_matches_the_pulse_times_within_resolution():
    rec = simulate("rotor-kit", "normal", seconds=1.0, seed=3)
    s = timer0_setup(200.0, 60)
    cap = capture_pulses(rec.keyphasor, t0=rec.t0, n=rec.n, setup=s, fs=rec.fs,
                         latency_cycles=6)
    ar = make_arith("float64")
    state, omegas = keyphasor_init(ar=ar), []
    for k in range(rec.n):
        delta = cap.ticks[k] * s.tick_s
        state, *_ = keyphasor_step(state, bool(cap.pulse[k]), delta, fs=rec.fs, ar=ar)
        if cap.pulse[k]:
            omegas.append(float(state.omega))
    periods = np.diff(rec.keyphasor)
    truth = 2 * np.pi / periods[-len(omegas) + 1:]
    rel = np.abs(np.array(omegas[1:]) - truth) / truth
    assert rel.max() <= 2 * s.tick_s / periods.min()            # one tick at each end
