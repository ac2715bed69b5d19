"""Interrupts: events, their IF bits, entry through the vector table, IDLE (docs/iss.md).

The loop compares its cycle count with one cycle, ``ctl[K_NEXT]``, after every word; only when
it is reached does it call :func:`service`, which

1. sets the IF bit of every event due by now: TINT0 / TINT1 (bits 8, 9) at each timer's next
   TINT (devices.py), the photo switch's IF bit at each edge (``origin + offset``, the offsets
   in cycles from a recording's pulse times, the origin the cycle timer 1 was started);
   an event that finds its bit still set is counted as missed;
2. stops the run if the cycle limit is reached (the pending bits stay set);
3. takes the highest-priority interrupt (lowest IF bit) of ``IF & IE`` if ST.GIE is set and
   the word that would follow is not a delay slot and no RPTS is repeating [SPRU031 §7.1-7.2,
   c3x.md §7.2]: the IF bit is cleared, GIE cleared, the address of the next word pushed at
   ``*++SP``, and PC loaded from the vector word ``(IF >> 16 << 8) + bit + 1`` (the 'C32's
   relocatable table, ITTP = IF bits 31-16; INT0 is vector 1, TINT0 vector 9 [c3x.md §7.4-
   7.5]); the entry costs ``ctl[K_ENTRY]`` cycles (:data:`ENTRY_CYCLES`);
4. sets the next compare: the earliest event or the limit, or this very cycle again while an
   enabled interrupt is pending but held off (a delay slot, an RPTS).

A write to ST, IE, IF (or any register above them) and RETI set ``K_NEXT`` to 0, so an
interrupt enabled by software is seen after that word; so does a timer write.
"""

from fractions import Fraction

import numpy as np
from numba import njit

from . import layout as L
from .devices import CP, TICK_CYCLES

__all__ = ["service", "idle_wait", "pulse_edges", "ENTRY_CYCLES", "TRAP_CYCLES", "SYNC_CYCLES",
           "IF_NAMES", "PHOTO_SWITCH_INT"]

M24 = 0xFFFFFF
_SP, _ST, _IE, _IF = 20, 21, 22, 23
TRAP_CYCLES = 5
"""TRAP*cond*'s cycles [SPRU031 13-243], which an interrupt entry resembles (c3x.md §7.5)."""
SYNC_CYCLES = 2
"""Cycles to synchronise the request and finish the word it arrives in: a choice (TI gives
no latency; c3x.md §7.5 suggests 5-8 in all)."""
ENTRY_CYCLES = TRAP_CYCLES + SYNC_CYCLES
"""Default cycles from a request seen at a word boundary to the decode of the ISR's first
word (``Machine(interrupt_entry=...)``)."""
IF_NAMES = ("INT0", "INT1", "INT2", "INT3", "XINT0", "RINT0", "IF6", "IF7", "TINT0", "TINT1",
            "DINT0", "DINT1")
"""The IF/IE bits the 'C32 uses, bit 0 first [SPRU031 §3.1.8]; vector = bit + 1."""
PHOTO_SWITCH_INT = 0
"""The external interrupt the photo switch drives by default: INT0, the highest priority, so
a pulse's latch is not delayed behind TINT0's service (firmware_model names no INTn)."""
_MASK = (1 << L.IF_BITS) - 1
_TINT = 8


@njit(cache=True, inline="always")
def _fire(regs, ctl, bit):
    if regs[_IF] >> bit & 1:
        ctl[L.K_MISSED] += 1
    regs[_IF] |= 1 << bit


@njit(cache=True, inline="always")
def _timer_events(regs, ctl, now):
    for i in range(2):
        b = L.K_TIMER + i * L.TIMER_SLOTS
        t = ctl[b + L.T_NEXT]
        if t <= now:
            step = TICK_CYCLES * ctl[b + L.T_PERIOD]
            if ctl[b + L.T_CTRL] & CP:            # clock mode: every second reset
                step *= 2
            k = (now - t) // step + 1
            ctl[L.K_MISSED] += k - 1
            ctl[b + L.T_NEXT] = t + k * step
            _fire(regs, ctl, _TINT + i)


@njit(cache=True, inline="always")
def _next_pulse(ctl):
    i = ctl[L.K_PULSE_NEXT]
    if ctl[L.K_PULSE_ORIGIN] < 0 or i >= ctl[L.K_PULSE_N]:
        return L.NEVER
    return ctl[L.K_PULSE_ORIGIN] + ctl[ctl[L.K_PULSE_AT] + i]


@njit(cache=True, inline="always")
def _events(regs, ctl, now):
    _timer_events(regs, ctl, now)
    while _next_pulse(ctl) <= now:
        ctl[L.K_PULSE_NEXT] += 1
        _fire(regs, ctl, ctl[L.K_PULSE_BIT])


@njit(cache=True, inline="always")
def _earliest(ctl, enabled):
    """The next event cycle, of every source or (``enabled`` >= 0) of those whose bit is set."""
    t = L.NEVER
    for i in range(2):
        b = L.K_TIMER + i * L.TIMER_SLOTS
        if enabled < 0 or enabled >> (_TINT + i) & 1:
            t = min(t, ctl[b + L.T_NEXT])
    if enabled < 0 or enabled >> ctl[L.K_PULSE_BIT] & 1:
        t = min(t, _next_pulse(ctl))
    return t


@njit(cache=True, _nrt=False)
def service(regs, mem, mpages, ctl, npc, blocked):
    """Events due by now, then an interrupt if one can be taken -> (next pc, stop).

    ``npc`` is the word the loop runs next, ``blocked`` whether it is a delay slot or an RPTS
    repeat.  ``stop`` is 1 when the cycle limit is reached (nothing taken).
    """
    now = ctl[L.K_CYCLES]
    _events(regs, ctl, now)
    if now >= ctl[L.K_LIMIT]:
        ctl[L.K_NEXT] = 0
        return npc, 1
    pending = regs[_IF] & regs[_IE] & _MASK
    pc = npc
    if pending and regs[_ST] & L.ST_GIE and not blocked:
        bit = 0
        while not pending >> bit & 1:
            bit += 1
        regs[_IF] &= ~(1 << bit)
        regs[_ST] &= ~L.ST_GIE
        ctl[L.K_TAKEN + bit] += 1
        regs[_SP] = (regs[_SP] + 1) & 0xFFFFFFFF
        a = regs[_SP] & M24
        vector = ((regs[_IF] >> 16 & 0xFFFF) << 8) + bit + 1
        p, q = mpages[a >> 8], mpages[vector >> 8]
        if p == -1 or q == -1:                    # an unbacked stack or table
            ctl[L.K_FAULT] = a if p == -1 else vector
            return npc, 0
        mem[(p if p >= 0 else -2 - p) * 256 + (a & 255)] = npc
        pc = mem[(q if q >= 0 else -2 - q) * 256 + (vector & 255)] & M24
        now += ctl[L.K_ENTRY]
        ctl[L.K_CYCLES] = now
        pending = 0
    if pending and regs[_ST] & L.ST_GIE:
        ctl[L.K_NEXT] = now                       # held off: look again after the next word
    else:
        ctl[L.K_NEXT] = min(_earliest(ctl, -1), ctl[L.K_LIMIT])
    return pc, 0


@njit(cache=True, _nrt=False)
def idle_wait(regs, ctl):
    """IDLE's wait: advance the cycle count to the next enabled request -> run status, or -1
    to go on (``service`` then takes the interrupt).

    Nothing enabled to come: ``RUN_IDLE`` (a later run carries on after IDLE).  The limit
    before it: ``RUN_LIMIT``, the CPU still idle (a later run keeps waiting).
    """
    now = ctl[L.K_CYCLES]
    enabled = regs[_IE] & _MASK
    wake = now if regs[_IF] & enabled else _earliest(ctl, enabled)
    if wake >= L.NEVER:
        ctl[L.K_IDLING] = 0
        return L.RUN_IDLE
    limit = ctl[L.K_LIMIT]
    if wake > limit:
        if limit > now:
            ctl[L.K_IDLE_CYCLES] += limit - now
            ctl[L.K_CYCLES] = limit
        ctl[L.K_IDLING] = 1
        _events(regs, ctl, max(now, limit))
        return L.RUN_LIMIT
    ctl[L.K_IDLE_CYCLES] += wake - now
    ctl[L.K_CYCLES] = wake
    ctl[L.K_IDLING] = 0
    ctl[L.K_NEXT] = 0
    return -1


def pulse_edges(times, *, f_h1: float, t0: float = 0.0, decimals: int = 9) -> np.ndarray:
    """Cycle offsets of photo-switch edges from pulse ``times`` (s, a recording's time base):
    floor((t - t0) f(H1)), exact on the recording format's ``decimals`` grid, the origin
    ``t0`` being the instant timer 1 starts (the firmware starts its timers at the first
    sample: firmware_model/timer.py).  An edge inside a cycle is seen in that cycle."""
    scale = 10 ** decimals
    rate = Fraction(f_h1) / scale
    dt = np.round(np.asarray(times, dtype=np.float64) * scale).astype(np.int64) \
        - int(round(t0 * scale))
    if np.any(dt < 0) or np.any(np.diff(dt) < 0):
        raise ValueError("pulse times must be increasing and not before t0")
    return dt * rate.numerator // rate.denominator
