"""The cycle model: a scoreboard over the C3x pipeline's resources (docs/iss.md "Cycles").

Each word's earliest decode cycle is the max over the timestamps of what it needs: the cycle
the previous word leaves decode (the running count ``ctl[K_CYCLES]``) and the ready cycle of
each register group it uses in decode ({AR0-7, IR0, IR1, BK}, {DP}, {SP}; SPRU031 §8.2.2).
It then costs its base cycles (1 a word; 4 a standard branch, call, return, RPTS or RPTB
setup; 5 CALL*cond*; 1 a delayed branch: §7.2, c3x.md §7.2) plus the cycles its memory
accesses need beyond one: each on-chip RAM block serves 2 accesses a cycle, the external bus
one access of 1 + wait states cycles (a write 2 + wait states), the peripheral bus one a cycle
(c3x.md §7.3-7.4).  Its accesses are its own fetch (none for a repeated RPTS word, none for a
cache hit: cache.py), its memory operands and its stack word.  A group it writes in execute is
ready for the decode of a word 2 cycles after its own execute cycle: a user next in line waits
2 cycles, one after it 1 (§8.2.2).

The decoder fills the columns once per word (``annotate``); ``charge`` is inlined into the
loop.  The costs of ``firmware_model/cycles.py`` are the project's other model; this one is
derived from the rules and shares no number with it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as L
from .cache import cache_clear, cache_fetch

__all__ = ["annotate", "page_costs", "charge", "EXECUTE_LAG"]

M24 = 0xFFFFFF
_SP, _ST = 20, 21
EXECUTE_LAG = 2
"""Cycles from a word's decode to its execute (decode, read, execute): a group written in
execute is usable by a decode EXECUTE_LAG + 1 cycles after the writer's decode."""

_STANDARD = {L.OP_BR: 4, L.OP_BCOND: 4, L.OP_DBCOND: 4, L.OP_CALL: 4, L.OP_CALLCOND: 5,
             L.OP_RETS: 4, L.OP_RETI: 4, L.OP_RPTS: 4, L.OP_RPTB: 4}
_SP_USERS = (L.OP_PUSH, L.OP_PUSHF, L.OP_POP, L.OP_POPF, L.OP_CALL, L.OP_CALLCOND, L.OP_RETS,
             L.OP_RETI)
_PUSHES = (L.OP_PUSH, L.OP_PUSHF, L.OP_CALL, L.OP_CALLCOND)
_NO_WRITE = (L.OP_PUSH, L.OP_PUSHF, L.OP_DBCOND)     # DST names a register read (or ARAU-updated)
_STORES = (L.OP_STF, L.OP_STI)


def _group(reg: int) -> int:
    """Register group bit of register number ``reg`` (0 outside the three groups)."""
    if 8 <= reg <= 15 or 17 <= reg <= 19:
        return L.G_AR
    return {16: L.G_DP, 20: L.G_SP}.get(reg, 0)


def _uses(mode: int) -> int:
    if mode == L.M_NONE:
        return 0
    return L.G_DP if mode == L.M_DIRECT else L.G_AR


def annotate(row: np.ndarray) -> None:
    """Fill a decoded row's cycle columns (base, groups used and written, accesses)."""
    op, op2 = int(row[L.C_OP]), int(row[L.C_OP2])
    base = _STANDARD.get(op, 1)
    if row[L.C_DELAYED]:
        base = 1
    use = _uses(int(row[L.C_M0])) | _uses(int(row[L.C_M1]))
    if op in _SP_USERS:
        use |= L.G_SP
    if op == L.OP_DBCOND:
        use |= L.G_AR
    write = 0
    if op not in _NO_WRITE:
        write = _group(int(row[L.C_DST])) | _group(int(row[L.C_DST2]))
    acc = [L.ACC_READ if row[L.C_M0] != L.M_NONE else L.ACC_NONE,
           L.ACC_READ if row[L.C_M1] != L.M_NONE else L.ACC_NONE]
    if op == L.OP_NOP:
        acc[0] = L.ACC_NONE                          # the address update only
    for o, slot in ((op, L.C_S2K), (op2, L.C_S4K)):
        if o in _STORES and row[slot] in (L.SK_MEM0, L.SK_MEM1):
            acc[row[slot] - L.SK_MEM0] = L.ACC_WRITE
    stack = L.STACK_NONE
    if op in _SP_USERS:
        stack = L.STACK_PUSH if op in _PUSHES else L.STACK_POP
    row[[L.C_BASE, L.C_GUSE, L.C_GWRITE, L.C_ACC0, L.C_ACC1, L.C_STACK]] = (
        base, use, write, acc[0], acc[1], stack)


def page_costs(regions) -> np.ndarray:
    """The cost word of every 256-word page (layout.R_*, wait states << 4) from the map."""
    costs = np.full(L.NPAGES, L.R_BUS, dtype=np.int64)
    ram = 0
    for r in sorted(regions, key=lambda r: r.start):
        if r.kind == "ram":
            res, ram = (L.R_RAM0, L.R_RAM1)[min(ram, 1)], ram + 1
        else:
            res = L.R_PERIPH if r.kind == "peripheral" else L.R_BUS
        costs[r.start >> L.PAGE_BITS:(r.end >> L.PAGE_BITS) + 1] = res | r.wait_states << 4
    return costs


@njit(cache=True, inline="always")
def _access(pcost, a, write, r0, r1, bus, per):
    c = pcost[a >> 8]
    res = c & 15
    if res == L.R_RAM0:
        r0 += 1
    elif res == L.R_RAM1:
        r1 += 1
    elif res == L.R_BUS:
        bus += 1 + (c >> 4) + write
    else:
        per += 1
    return r0, r1, bus, per


@njit(cache=True, inline="always")
def charge(table, ri, pc, ea0, ea1, regs, ctl, pcost, cache, cond, st):
    """Cycles of the word at row ``ri``, before it runs; advances the scoreboard in ``ctl``."""
    now = ctl[L.K_CYCLES]
    t = now
    use = table[ri, L.C_GUSE]
    if use:
        if use & L.G_AR and ctl[L.K_READY_AR] > t:
            t = ctl[L.K_READY_AR]
        if use & L.G_DP and ctl[L.K_READY_DP] > t:
            t = ctl[L.K_READY_DP]
        if use & L.G_SP and ctl[L.K_READY_SP] > t:
            t = ctl[L.K_READY_SP]
    ctl[L.K_NOW] = t                     # a device access's time (devices.py)
    if st & L.ST_CC:
        cache_clear(cache)
        regs[_ST] &= ~L.ST_CC
    r0 = r1 = bus = per = 0
    if ctl[L.K_NOFETCH]:
        ctl[L.K_NOFETCH] = 0
    elif pcost[pc >> 8] & 15 != L.R_BUS or not cache_fetch(cache, pc, st):
        r0, r1, bus, per = _access(pcost, pc, 0, r0, r1, bus, per)
    acc = table[ri, L.C_ACC0]
    if acc:
        r0, r1, bus, per = _access(pcost, ea0, acc - 1, r0, r1, bus, per)
    acc = table[ri, L.C_ACC1]
    if acc:
        r0, r1, bus, per = _access(pcost, ea1, acc - 1, r0, r1, bus, per)
    stack = table[ri, L.C_STACK]
    if stack:
        op = table[ri, L.C_OP]
        if (op != L.OP_CALLCOND and op != L.OP_RETS and op != L.OP_RETI) \
                or cond[table[ri, L.C_COND], st & 0x7F]:
            if stack == L.STACK_POP:
                r0, r1, bus, per = _access(pcost, regs[_SP] & M24, 0, r0, r1, bus, per)
            else:
                r0, r1, bus, per = _access(pcost, (regs[_SP] + 1) & M24, 1, r0, r1, bus, per)
    extra = max((r0 + 1) >> 1, (r1 + 1) >> 1, bus, per, 1) - 1
    busy = table[ri, L.C_BASE] + extra
    write = table[ri, L.C_GWRITE]
    if write:
        ready = t + busy + EXECUTE_LAG
        if write & L.G_AR:
            ctl[L.K_READY_AR] = ready
        if write & L.G_DP:
            ctl[L.K_READY_DP] = ready
        if write & L.G_SP:
            ctl[L.K_READY_SP] = ready
    ctl[L.K_CYCLES] = t + busy
    return t + busy - now
