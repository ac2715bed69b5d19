"""Timer 0 period rounding per clock grade; the photo-switch latch read from timer 1."""

import numpy as np
import pytest

from dsp.formats import make_arith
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


@pytest.mark.parametrize("clock", [40, 50, 60])
def test_latch_is_exact_on_the_tick_lattice_and_a_chunk_latches_as_the_whole(clock):
    """Pulse times on the recording format's 1 ns grid, many of them exactly on a timer tick
    (where a float product (t - t0) f_timer lands on either side of the integer by rounding):
    every latch equals the exact floor((t - t0) f_timer + latency/2) computed with fractions,
    and a chunk starting at sample m (its own t0 = m / fs) gives the same pulses and counts as
    the whole recording from row m on."""
    from fractions import Fraction
    fs, n, lat, m = 200.0, 4000, 6, 1237
    setup = timer0_setup(fs, clock)
    rng = np.random.default_rng(clock)
    ticks = np.sort(rng.choice(n * setup.period - 8, size=300, replace=False)) + 1
    ns = np.round(ticks / setup.f_timer * 1e9)               # on (or within 1 ns of) a tick
    times = ns / 1e9 + 0.0
    whole = capture_pulses(times, t0=0.0, n=n, setup=setup, fs=fs, latency_cycles=lat)
    f = Fraction(setup.f_timer)
    exact = [(Fraction(int(t)) / 10 ** 9 * f + Fraction(lat, 2)).__floor__() for t in ns]
    rows = np.flatnonzero(whole.pulse)
    pairs = [(-(-x // setup.period), x) for x in exact]          # first TINT0 at/after the latch
    pairs = [(r, x) for r, x in pairs if r < n]                   # beyond the last sample: dropped
    want_rows, exact = [r for r, _ in pairs], [x for _, x in pairs]
    assert rows.tolist() == sorted(set(want_rows))
    last = dict(zip(want_rows, exact))          # two pulses in one period: the later latch stands
    k = np.array(list(last))
    want_ticks = (k * setup.period - np.array(list(last.values()))) % (1 << 32)
    np.testing.assert_array_equal(whole.ticks[k], want_ticks)
    t0 = m / fs
    part = capture_pulses(times[times >= t0 - 1e-3], t0=t0, n=n - m, setup=setup, fs=fs,
                          latency_cycles=lat)
    np.testing.assert_array_equal(part.pulse, whole.pulse[m:])
    np.testing.assert_array_equal(part.ticks, whole.ticks[m:])
