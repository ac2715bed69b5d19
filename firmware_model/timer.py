"""Timer 0 paces the sampling; free-running timer 1 times the photo-switch pulses.

Timers [TI SPRU031 §12.1; docs/reference/c3x.md §7.6]: internal clock f_timer = f(H1) / 2; the
32-bit counter counts up and resets when it equals the period register; in pulse mode TINT0
fires at f_timer / period.  The firmware programs ``period = round(f_timer / rate)`` -- an
integer -- so the achieved rate is f_timer / period, reported beside the requested one.

The C3x timers have no capture register.  The photo switch drives an external interrupt whose
service routine reads timer 1's counter (TI SPRU031 §7.5, §12.1), so the latched count is the
count at pulse time + interrupt latency, truncated to a whole tick.  The sample ISR takes the
TINT0 instant as its reference: timer 1 runs from the same clock, started with timer 0 at the
first sample, so sample k is count k * period (mod 2**32).  The firmware's delta (time from
the pulse to the sample instant, dsp.keyphasor) is ``(k * period - latch) * tick``.

``ideal=True`` reproduces the recording's own pulse bookkeeping instead (exact pulse times,
the row convention of docs/recording-format.md), so a float64 firmware run can be held bit
for bit against the host feature pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from firmware_model.cycles import CLOCKS

__all__ = ["TimerSetup", "timer0_setup", "PulseCapture", "capture_pulses", "pulse_rows",
           "TIME_DECIMALS"]

_COUNTER_MOD = 1 << 32
TIME_DECIMALS = 9           # the recording format's time resolution (docs/recording-format.md)


@dataclass(frozen=True)
class TimerSetup:
    """Timer 0 programming for a sample rate on a clock grade."""

    clock: int
    f_h1: float
    f_timer: float
    period: int
    rate_requested: float
    rate_achieved: float

    @property
    def tick_s(self) -> float:
        """One timer count (s): 2 / f(H1)."""
        return 1.0 / self.f_timer

    @property
    def budget_cycles(self) -> int:
        """Instruction cycles between two TINT0: 2 * period."""
        return 2 * self.period


def timer0_setup(rate: float, clock: int) -> TimerSetup:
    """Period register for ``rate`` Hz on a C32-``clock`` (pulse mode, internal clock).

    Parameters
    ----------
    rate : float
        Requested sample rate (Hz).
    clock : {40, 50, 60}
        Clock grade (MHz CLKIN); f(H1) = CLKIN / 2 (docs/reference/c3x.md §7.1).

    Raises
    ------
    ValueError
        Unknown grade, or a rate the 32-bit period cannot give (period < 1 or >= 2**32).
    """
    if clock not in CLOCKS:
        raise ValueError(f"clock grade {clock!r}; expected one of {sorted(CLOCKS)}")
    f_h1 = float(CLOCKS[clock])
    f_timer = f_h1 / 2.0
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"sample rate must be positive, got {rate!r}")
    period = int(round(f_timer / rate))
    if not 1 <= period < _COUNTER_MOD:
        raise ValueError(f"rate {rate:g} Hz needs timer period {period}, outside 1..2**32-1")
    return TimerSetup(clock, f_h1, f_timer, period, float(rate), f_timer / period)


@dataclass(frozen=True)
class PulseCapture:
    """Per-sample pulse flag and tick count from the pulse latch to the sample (timer 1).

    ``ticks`` is an int64 count for a hardware capture; ``delta`` is the exact time (s) of an
    ideal capture (then ``ticks`` is None).  ``dropped`` counts pulses latched after the last
    sample, ``overwritten`` pulses replaced by a later one in the same sample interval.
    """

    pulse: np.ndarray
    ticks: np.ndarray | None
    delta: np.ndarray | None
    dropped: int
    overwritten: int


def capture_pulses(times, *, t0: float, n: int, setup: TimerSetup, fs: float,
                   latency_cycles: int, ideal: bool = False) -> PulseCapture:
    """The photo-switch ISR's latches, as the sample ISR sees them.

    Parameters
    ----------
    times : array_like
        Pulse times (s), increasing, on the recording's time base.
    t0 : float
        Time of sample 0 (s); timers start there.
    n : int
        Number of samples.
    setup : TimerSetup
        Timer 0 programming (period, tick).
    fs : float
        The recording's sample rate (ideal capture only).
    latency_cycles : int
        Photo-switch interrupt latency (H1 cycles) before the ISR reads timer 1.
    ideal : bool
        Exact pulse times instead of the timer latch.
    """
    times = np.asarray(times, dtype=np.float64)
    if ideal:
        return _ideal(times, t0, n, fs)
    lat = latency_cycles
    if isinstance(lat, bool) or not isinstance(lat, int) or lat < 0:
        raise ValueError(f"latency_cycles must be an integer >= 0, got {latency_cycles!r}")
    latch = _latch_ticks(times, t0, setup.f_timer, latency_cycles)
    rows = -(-latch // setup.period)                 # first TINT0 at or after the latch
    inside = (rows >= 0) & (rows < n)
    rows, latch = rows[inside], latch[inside]
    pulse, ticks = np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64)
    pulse[rows] = True
    count_k = (rows * setup.period) % _COUNTER_MOD        # timer 1 at the TINT0 of sample k
    ticks[rows] = (count_k - latch % _COUNTER_MOD) % _COUNTER_MOD
    return PulseCapture(pulse, ticks, None, int(np.count_nonzero(~inside)),
                        int(rows.size - np.unique(rows).size))


def _latch_ticks(times: np.ndarray, t0: float, f_timer: float, latency_cycles: int) -> np.ndarray:
    """Timer-1 count at each pulse's latch, floor((t - t0) f_timer + latency/2), in exact
    integers: times on the recording format's 1 ns grid, f_timer / 1e9 = p / q reduced.  A
    float product lands on either side of an integer count by rounding alone (the counts are
    integers for many pulse times), so a chunk's own t0 would latch some pulses one tick
    apart from the whole recording's."""
    rate = Fraction(f_timer) / 10 ** TIME_DECIMALS
    p, q = rate.numerator, rate.denominator
    dt = np.round(times * 10 ** TIME_DECIMALS).astype(np.int64) \
        - int(round(t0 * 10 ** TIME_DECIMALS))
    return (2 * p * dt + latency_cycles * q) // (2 * q)


def pulse_rows(times: np.ndarray, t0: float, fs: float) -> np.ndarray:
    """The recording format's row rule: sample index k of the interval (t_{k-1}, t_k] holding
    each pulse time (times on the format's 1 ns grid; docs/recording-format.md)."""
    pos = (np.round(np.asarray(times, dtype=np.float64), TIME_DECIMALS) - t0) * fs
    return np.ceil(pos - 1e-6).astype(np.int64)


def _ideal(times: np.ndarray, t0: float, n: int, fs: float) -> PulseCapture:
    """Exact times, the recording format's row rule (each pulse on the row ending its interval)."""
    rows = pulse_rows(times, t0, fs)
    inside = (rows >= 0) & (rows < n)
    rows, times_in = rows[inside], times[inside]
    t = t0 + np.arange(n) / fs
    pulse, delta = np.zeros(n, dtype=bool), np.zeros(n)
    pulse[rows] = True
    delta[rows] = np.clip(t[rows] - times_in, 0.0, np.nextafter(1.0 / fs, 0.0))
    return PulseCapture(pulse, None, delta, int(np.count_nonzero(~inside)),
                        int(rows.size - np.unique(rows).size))
