"""Shaft angle and speed from the once-per-revolution photo switch, as firmware computes them.

Per sample the acquisition gives a pulse flag and, when a pulse fell in the last sample interval,
``delta``: the time from the pulse to the sample instant (s, in [0, T)), which the firmware gets
from the free-running timer it latched in the photo-switch interrupt.  From those:

  period   = time between the last two pulses (s) = since(k-1) + T - delta at a pulse
  omega    = 2 pi / period (rad/s): the mean speed over the last revolution, i.e. the speed at
             its mid-time for a linear ramp; domega = (omega - omega_prev) / ((period +
             period_prev) / 2) (rad/s^2), exact for a linear ramp; both held between pulses
  since(k) = time since the last pulse (delta at a pulse, since(k-1) + T otherwise)
  phi      = omega since + domega since^2 / 2     (phase extrapolation from the last pulse, rad)
  dphi     = omega + domega since,  ddphi = domega

These are the phi, phi', phi'' of the paper's forcing terms (eqs. 24-26, 45).  The angle is
measured from the keyphasor mark, so it differs from the unbalance angle by the constant phi0
the model estimates.  The first pulse only starts the count: the time from power-up to it is
not a revolution (a pulse in the first sample gave omega = 2 pi / 5 ms, 6.7e4 rad/s, and an SVF
forcing state 7e4 times its running range), so omega and period stay 0 until the second pulse.
``valid`` turns on after three pulses (omega needs two, domega three);
``lost`` flags a dropout: no pulse for more than 1.5 periods.  Once valid, a pulse sooner than
3/4 of the last period is a glitch (a spurious edge: the rotor cannot gain a third of its speed
in one revolution -- from rest at constant acceleration the period ratio after the third pulse
is >= 0.84): it is ignored and counted in ``glitches``.  Control flow is data-independent
(every branch is a conditional load), so one call serves a batch of streams.

Schedule: state words since, period, omega, domega, pulses (a float counter saturating at 3)
and glitches (a float counter, exact to 2**24) are loaded, updated in registers and stored
each sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["KeyphasorState", "keyphasor_init", "keyphasor_step", "keyphasor_run", "half_angle"]

_DROPOUT = 1.5
_GLITCH = 0.75


@dataclass
class KeyphasorState:
    """State words of the keyphasor kernel (memory, between samples)."""

    since: object
    period: object
    omega: object
    domega: object
    pulses: object
    glitches: object


def keyphasor_init(*, ar, batch: tuple = ()) -> KeyphasorState:
    """Zero state: no pulse seen yet."""
    zero = ar.encode(np.zeros(batch) if batch else 0.0)
    return KeyphasorState(zero, zero, zero, zero, zero, zero)


def keyphasor_step(state: KeyphasorState, pulse, delta, *, fs: float, ar):
    """One sample; returns (state, phi, dphi, ddphi, valid, lost) -- angles as registers."""
    t = ar.const(1.0 / fs)
    since, omega_old = ar.load(state.since), ar.load(state.omega)
    d = ar.load(delta)
    period_new = ar.add(since, ar.sub(t, d))
    pulses = ar.load(state.pulses)
    after_one = ar.gt(pulses, ar.const(0.5))
    # before the first pulse ``since`` counts from power-up, not from a pulse: the reciprocals
    # are taken of 1 s instead (their results are not kept), so no register leaves the range
    # a period spans (2 pi / period' of a first pulse in the first sample saturated fixed
    # point, and between the first two pulses domega' = (2 pi / T) (2 / T) = 5e5 rad/s^2)
    timing = ar.where(after_one, period_new, ar.const(1.0))
    inv = ar.recip(timing)
    omega_new = ar.mul(ar.const(2.0 * math.pi), inv)
    period_old = ar.load(state.period)
    # likewise the last period until the second pulse sets one (0 made 1/span 2/T)
    last = ar.where(ar.gt(pulses, ar.const(1.5)), period_old, ar.const(1.0))
    span = ar.mul(ar.const(0.5), ar.add(timing, last))   # mid-revolution to mid
    domega_new = ar.mul(ar.sub(omega_new, omega_old), ar.recip(span))
    early = ar.lt(period_new, ar.mul(ar.const(_GLITCH), period_old))
    glitch = pulse & ar.gt(pulses, ar.const(2.5)) & early
    glitches = ar.load(state.glitches)
    glitches = ar.where(glitch, ar.add(glitches, ar.const(1.0)), glitches)
    pulse = pulse & np.logical_not(glitch)
    seen = ar.where(pulse, ar.add(pulses, ar.const(1.0)), pulses)
    seen = ar.where(ar.gt(seen, ar.const(3.0)), ar.const(3.0), seen)
    timed = pulse & after_one               # a pulse with one before it: a period
    omega = ar.where(timed, omega_new, omega_old)
    domega = ar.where(pulse & ar.gt(seen, ar.const(2.5)), domega_new, ar.load(state.domega))
    period = ar.where(timed, period_new, period_old)
    since = ar.where(pulse, d, ar.add(since, t))
    state = KeyphasorState(ar.store(since), ar.store(period), ar.store(omega),
                           ar.store(domega), ar.store(seen), ar.store(glitches))
    ds = ar.mul(domega, since)
    phi = ar.mul(since, ar.add(omega, ar.mul(ar.const(0.5), ds)))
    valid = ar.gt(seen, ar.const(2.5))
    lost = valid & ar.gt(since, ar.mul(ar.const(_DROPOUT), period))
    return state, phi, ar.add(omega, ds), domega, valid, lost


def half_angle(parity, since_old, since_new, phi, *, ar) -> tuple:
    """The angle of the ½X order, phi/2 + pi p: the revolution parity p (a word, 0 or 1)
    toggles at every accepted pulse -- a new revolution, where ``since`` restarts below its
    value of the sample before (a glitch leaves it running).  ``since_old``, ``since_new``: the
    keyphasor's ``since`` words before and after the step; ``phi`` its angle register.
    Returns (parity word, half-angle register).  Schedule: 3 LDF, CMPF, SUBF, LDFcond, MPYF,
    MPYF + ADDF (mac), STF."""
    p = ar.load(parity)
    new_turn = ar.lt(ar.load(since_new), ar.load(since_old))
    p = ar.where(new_turn, ar.sub(ar.const(1.0), p), p)
    return ar.store(p), ar.mac(ar.mul(ar.const(0.5), phi), p, ar.const(math.pi))


def keyphasor_run(pulse, delta, *, fs: float, ar) -> dict:
    """Run over arrays (K, *batch) of pulse flags and deltas; float64 histories of each output."""
    pulse, delta = np.asarray(pulse, dtype=bool), np.asarray(delta, dtype=np.float64)
    if pulse.shape != delta.shape:
        raise ValueError(f"pulse and delta shapes differ: {pulse.shape} vs {delta.shape}")
    if not np.all(np.isfinite(delta)) or np.any((delta < 0) | (delta >= 1.0 / fs)):
        raise ValueError("delta must be finite and in [0, 1/fs)")
    state = keyphasor_init(ar=ar, batch=pulse.shape[1:])
    out = {k: np.empty(pulse.shape) for k in ("phi", "dphi", "ddphi")}
    flags = {k: np.empty(pulse.shape, dtype=bool) for k in ("valid", "lost")}
    for k in range(pulse.shape[0]):
        p = pulse[k] if pulse.ndim > 1 else bool(pulse[k])
        state, phi, dphi, ddphi, valid, lost = keyphasor_step(
            state, p, ar.encode(delta[k]), fs=fs, ar=ar)
        for name, v in (("phi", phi), ("dphi", dphi), ("ddphi", ddphi)):
            out[name][k] = ar.to_float(v)
        flags["valid"][k], flags["lost"][k] = valid, lost
    return {**out, **flags}
