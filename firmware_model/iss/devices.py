"""The devices the firmware touches: timers 0 and 1, the ADC and the host link (docs/iss.md).

A device page's entry in the memory page map is ``-2 - backing page`` (memory.py): the loop's
fast path (``page >= 0``) is unchanged, and an access there comes here.  A register this
module does not model (DMA, serial port, strobe controls) reads and writes the backing page as
plain memory.  The addresses are ``firmware_model.memmap``'s.

Timers [SPRU031 §12.1, c3x.md §7.6]: nothing ticks per cycle.  Each timer keeps the count at
its last rebase and the cycle of that tick; its counter at cycle t is derived from them when
read: it counts every 2 cycles (f(H1) / 2, CLKSRC = 1), from 0 up, and resets to 0 when it
reaches the period, so it shows 0 .. period - 1 and the interval is ``period`` ticks.  The next
TINT is a cycle in ``ctl`` that the loop compares once a word (interrupts.py).  Global control
bits (SPRU031 §12.1.2 as recalled, not checked against the page): GO 6 (zero the counter and
start; reads 0), HLD_ 7 (0 holds the counter), C/P_ 8 (1: clock mode, TINT every second
reset), CLKSRC 9 (1: internal clock; an external TCLK is not modelled, so 0 stops the count).

ADC: a read of ``adc_y1`` / ``adc_y2`` on IOSTRB returns that channel's next code (sign
extended to 32 bits); a read past the last code stops the run as a fault.  Host link: a write
to ``hostlink_fifo`` appends the word; words beyond the capacity are dropped and counted.
"""

import numpy as np
from numba import njit

from ..memmap import DEVICE_ADDRESSES, PERIPHERAL_REGISTERS
from . import layout as L

__all__ = ["device_read", "device_write", "timer_count", "DEVICE_PAGES", "GO", "HLD", "CP",
           "CLKSRC", "TICK_CYCLES"]

M32 = 0xFFFFFFFF
TICK_CYCLES = 2
"""Instruction cycles per timer count (internal clock f(H1) / 2)."""
GO, HLD, CP, CLKSRC = 0x40, 0x80, 0x100, 0x200
_T0_CTRL = PERIPHERAL_REGISTERS["timer0_ctrl"]
_T0_COUNT = PERIPHERAL_REGISTERS["timer0_count"]
_T0_PERIOD = PERIPHERAL_REGISTERS["timer0_period"]
_T1_CTRL = PERIPHERAL_REGISTERS["timer1_ctrl"]
_T1_COUNT = PERIPHERAL_REGISTERS["timer1_count"]
_T1_PERIOD = PERIPHERAL_REGISTERS["timer1_period"]
_ADC0, _ADC1 = DEVICE_ADDRESSES["adc_y1"], DEVICE_ADDRESSES["adc_y2"]
_HOST = DEVICE_ADDRESSES["hostlink_fifo"]
DEVICE_PAGES = tuple(sorted({a >> L.PAGE_BITS for a in (
    _T0_CTRL, _T0_COUNT, _T0_PERIOD, _T1_CTRL, _T1_COUNT, _T1_PERIOD, _ADC0, _ADC1, _HOST)}))
"""The 256-word pages whose accesses come here."""


@njit(cache=True, inline="always")
def _to_reset(base, period):
    """Ticks from count ``base`` to the next reset (the counter wraps at 2**32 if it is above
    the period)."""
    d = (period - base) & M32
    return d if d else 1 << 32


@njit(cache=True)
def timer_count(ctl, b, now):
    """Timer counter (slots from ``b``) at cycle ``now``, derived from its last rebase."""
    base = ctl[b + L.T_BASE]
    if not ctl[b + L.T_RUNNING]:
        return base
    ticks = (now - ctl[b + L.T_BASE_CYCLE]) // TICK_CYCLES
    period = ctl[b + L.T_PERIOD]
    d = _to_reset(base, period)
    if ticks < d:
        return (base + ticks) & M32
    if period == 0:
        return 0
    return (ticks - d) % period


@njit(cache=True)
def _schedule(ctl, b):
    """The cycle of the timer's next TINT after a rebase (NEVER if stopped or period 0)."""
    period = ctl[b + L.T_PERIOD]
    if not ctl[b + L.T_RUNNING] or period == 0:
        ctl[b + L.T_NEXT] = L.NEVER
        return
    ctl[b + L.T_NEXT] = ctl[b + L.T_BASE_CYCLE] \
        + TICK_CYCLES * _to_reset(ctl[b + L.T_BASE], period)


@njit(cache=True)
def _timer_write(ctl, b, reg, v, now):
    """A write to timer register ``reg`` (0 control, 1 counter, 2 period) at cycle ``now``."""
    count = timer_count(ctl, b, now)
    if ctl[b + L.T_RUNNING]:                  # keep the tick phase: rebase at the last tick
        ticks = (now - ctl[b + L.T_BASE_CYCLE]) // TICK_CYCLES
        ctl[b + L.T_BASE_CYCLE] += ticks * TICK_CYCLES
    else:
        ctl[b + L.T_BASE_CYCLE] = now
    ctl[b + L.T_BASE] = count
    if reg == 0:
        ctl[b + L.T_CTRL] = v & ~GO
        if v & HLD and v & GO:
            ctl[b + L.T_BASE] = 0
            ctl[b + L.T_BASE_CYCLE] = now
            if b != L.K_TIMER and ctl[L.K_PULSE_ORIGIN] < 0:
                ctl[L.K_PULSE_ORIGIN] = now       # the photo switch's times count from here
        ctl[b + L.T_RUNNING] = 1 if v & HLD and v & CLKSRC else 0
    elif reg == 1:
        ctl[b + L.T_BASE] = v
    else:
        ctl[b + L.T_PERIOD] = v
    _schedule(ctl, b)
    ctl[L.K_NEXT] = 0                         # the loop looks at the events again


@njit(cache=True, _nrt=False)
def device_read(mem, page, a, ctl):
    """The word a read of device address ``a`` returns (``page``: the backing page)."""
    now = ctl[L.K_NOW]
    t1 = L.K_TIMER + L.TIMER_SLOTS
    if a == _T0_COUNT:
        return timer_count(ctl, L.K_TIMER, now)
    if a == _T1_COUNT:
        return timer_count(ctl, t1, now)
    if a == _T0_CTRL:
        return ctl[L.K_TIMER + L.T_CTRL]
    if a == _T1_CTRL:
        return ctl[t1 + L.T_CTRL]
    if a == _T0_PERIOD:
        return ctl[L.K_TIMER + L.T_PERIOD]
    if a == _T1_PERIOD:
        return ctl[t1 + L.T_PERIOD]
    if a == _ADC0 or a == _ADC1:
        k = L.K_ADC_NEXT0 if a == _ADC0 else L.K_ADC_NEXT1
        i = ctl[k]
        n = ctl[L.K_ADC_N]
        if i >= n:
            if ctl[L.K_FAULT] < 0:
                ctl[L.K_FAULT] = a
            return 0
        ctl[k] = i + 1
        return ctl[ctl[L.K_ADC_AT] + (a - _ADC0) * n + i] & M32
    return mem[page * 256 + (a & 255)]


@njit(cache=True, _nrt=False)
def device_write(mem, page, a, v, ctl):
    """A write of ``v`` to device address ``a``."""
    now = ctl[L.K_NOW]
    t1 = L.K_TIMER + L.TIMER_SLOTS
    if _T0_CTRL <= a <= _T0_PERIOD and (a - _T0_CTRL) % 4 == 0:
        _timer_write(ctl, L.K_TIMER, (a - _T0_CTRL) // 4, v, now)
    elif _T1_CTRL <= a <= _T1_PERIOD and (a - _T1_CTRL) % 4 == 0:
        _timer_write(ctl, t1, (a - _T1_CTRL) // 4, v, now)
    elif a == _HOST:
        n = ctl[L.K_HOST_N]
        if n < ctl[L.K_HOST_CAP]:
            ctl[ctl[L.K_HOST_AT] + n] = v & M32
            ctl[L.K_HOST_N] = n + 1
        else:
            ctl[L.K_HOST_DROPPED] += 1
    else:
        mem[page * 256 + (a & 255)] = v


def empty_devices() -> np.ndarray:
    """Device slots as at reset: timers stopped (no TINT), no photo-switch origin yet."""
    ctl = np.zeros(L.NCTL, dtype=np.int64)
    for b in (L.K_TIMER, L.K_TIMER + L.TIMER_SLOTS):
        ctl[b + L.T_NEXT] = L.NEVER
    ctl[L.K_PULSE_ORIGIN] = -1
    ctl[L.K_LIMIT] = L.NEVER
    return ctl
