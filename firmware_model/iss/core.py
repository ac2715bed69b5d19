"""The simulator's loop: one ``@njit`` function over the decoded table (layout.py).

Per word: both memory operands' addresses first (the bits 15-8 operand's ARn update is the
one kept when both name one ARn [SPRU031 §13.4.2]), then every source is read, then results
are written (so a parallel word's halves see the old registers and memory [§13.4]), then the
delayed-branch countdown (three slots, §7.2) and the repeat check (RPTS/RPTB, §7.1: at the
end of the word at RE, RC - 1 -> RC, and while RC >= 0 back to RS).  Instructions are counted,
and with ``timed`` cycles too (pipeline.py, charged before the word runs).

Memory is one flat int64 array of 256-word pages and a 64 K-entry page map (address >> 8 ->
page, -1 where nothing is backed): one shift, one load and one add per access, with no hashing,
and the 16 M-word address space costs only the pages a program uses.  An access to an unbacked
page stops the run with the address (``K_FAULT``).

Speed: the helpers are inlined into the loop at numba's IR level (``inline="always"``) and the
loop is compiled without reference counting (``_nrt=False``: it allocates nothing, and numba
otherwise increfs and decrefs every array handed to a helper, atomically, on every word).
Measured on the 2-core test machine: a word of ADDI 75 M/s, NOP ~120 M/s, MPYF3 || ADDF3 with
circular operands 30 M/s; with reference counting and calls, 3-8 M/s.
"""

import numpy as np
from numba import njit

from dsp.formats import c3x

from . import layout as L
from .addressing import effective_address
from .alu import alu, image_flags
from .devices import device_read, device_write, empty_devices
from .interrupts import idle_wait, service
from .pipeline import charge

__all__ = ["run_table"]

M24 = 0xFFFFFF
M32 = 0xFFFFFFFF
_SP, _ST, _RS, _RE, _RC = 20, 21, 25, 26, 27
_SRC_FLOAT = L.SRC_FLOAT
_DST_FLOAT = L.DST_FLOAT
_COMPARES = L.COMPARES
_FLAG_MASK = L.FLAG_MASK
_STICKY = L.ST_LV | L.ST_LUF


@njit(cache=True, inline="always")
def _read(mem, mpages, a, ctl):
    p = mpages[a >> 8]
    if p < 0:
        if p < -1:                                  # a device page (devices.py)
            return device_read(mem, -2 - p, a, ctl)
        if ctl[L.K_FAULT] < 0:
            ctl[L.K_FAULT] = a
        return 0
    return mem[p * 256 + (a & 255)]


@njit(cache=True, inline="always")
def _write(mem, mpages, a, v, ctl):
    p = mpages[a >> 8]
    if p < 0:
        if p < -1:
            device_write(mem, -2 - p, a, v, ctl)
        elif ctl[L.K_FAULT] < 0:
            ctl[L.K_FAULT] = a
        return
    mem[p * 256 + (a & 255)] = v


@njit(cache=True, inline="always")
def _source(table, ri, col, as_float, ea0, ea1, regs, mem, mpages, ctl):
    """Source slot ``col`` (its kind column; the value follows): a 40-bit image for a float
    operation, else 32 bits."""
    kind = table[ri, col]
    v = table[ri, col + 1]
    if kind == L.SK_REG:
        return regs[v] if as_float else regs[v] & M32
    if kind == L.SK_IMM:
        return v
    if kind == L.SK_NONE:
        return 0
    w = _read(mem, mpages, ea0 if kind == L.SK_MEM0 else ea1, ctl)
    if as_float:
        return c3x.ldf_st(w)[0]
    return w


@njit(cache=True, inline="always")
def _set_flags(regs, op, fl):
    mask = _FLAG_MASK[op]
    if mask:
        regs[_ST] = (regs[_ST] & ~mask) | (fl & (mask | _STICKY))


@njit(cache=True, inline="always")
def _set_reg(regs, d, v, whole, ctl):
    """A result to register d: a float's 40 bits, or an integer's 32 (R0-R7 keep 39-32).
    A write to ST, IE, IF or above makes the loop look at the interrupts after this word."""
    if whole or d >= 8:
        regs[d] = v
        if d >= _ST:
            ctl[L.K_NEXT] = 0
    else:
        regs[d] = (regs[d] & 0xFF00000000) | v


@njit(cache=True, inline="always")
def _commit(op, r, fl, dst, store_kind, ea0, ea1, regs, mem, mpages, ctl):
    """Write one operation's result: a store to memory, a register, the flags."""
    if op == L.OP_STF or op == L.OP_STI:
        _write(mem, mpages, ea0 if store_kind == L.SK_MEM0 else ea1, r, ctl)
        return
    if _COMPARES[op]:
        _set_flags(regs, op, fl)
        return
    _set_reg(regs, dst, r, _DST_FLOAT[op], ctl)
    if dst < 8:                     # flags follow R0-R7 destinations only [§13, Bcond page]
        _set_flags(regs, op, fl)


@njit(cache=True, inline="always")
def _push(regs, mem, mpages, v, ctl):
    regs[_SP] = (regs[_SP] + 1) & M32
    _write(mem, mpages, regs[_SP] & M24, v, ctl)


@njit(cache=True, inline="always")
def _pop(regs, mem, mpages, ctl):
    v = _read(mem, mpages, regs[_SP] & M24, ctl)
    regs[_SP] = (regs[_SP] - 1) & M32
    return v


@njit(cache=True, _nrt=False)
def run_table(table, cpages, regs, mem, mpages, ctl, cond, budget, timed, pcost, cache, prof):
    """Run from ``ctl[K_PC]`` for at most ``budget`` words -> (status, words executed).

    With ``timed`` each word's cycles (pipeline.charge) are added to ``ctl[K_CYCLES]`` and to
    ``prof`` at the word's table row; ``pcost`` is the page cost map, ``cache`` the cache.
    After each word one compare with ``ctl[K_NEXT]`` decides whether the interrupts and
    events are looked at (interrupts.service).
    """
    pc = ctl[L.K_PC]
    dn = ctl[L.K_DELAY]
    dt = ctl[L.K_DTARGET]
    n = 0
    status = L.RUN_BUDGET
    if ctl[L.K_IDLING]:                     # an earlier run stopped in IDLE's wait
        s = idle_wait(regs, ctl)
        if s >= 0:
            return s, 0
        pc, stop = service(regs, mem, mpages, ctl, pc, False)
        if stop:
            ctl[L.K_PC] = pc
            return L.RUN_LIMIT, 0
    while n < budget:
        cp = cpages[pc >> 8]
        if cp < 0:
            status = L.RUN_NOCODE
            break
        ri = cp * 256 + (pc & 255)
        op = table[ri, L.C_OP]
        if op == L.OP_INVALID:
            status = L.RUN_INVALID
            break
        npc = pc + 1
        st = regs[_ST]
        ea0 = ea1 = ar0 = ar1 = 0
        m0 = table[ri, L.C_M0]
        m1 = table[ri, L.C_M1]
        if m0 >= 0:
            ea0, ar0 = effective_address(m0, table[ri, L.C_M0AR], table[ri, L.C_M0D], regs)
        if m1 >= 0:
            ea1, ar1 = effective_address(m1, table[ri, L.C_M1AR], table[ri, L.C_M1D], regs)
        if m0 >= 0 and m0 != L.M_DIRECT:
            regs[8 + table[ri, L.C_M0AR]] = ar0
        if m1 >= 0:
            regs[8 + table[ri, L.C_M1AR]] = ar1
        if timed:
            prof[ri] += charge(table, ri, pc, ea0, ea1, regs, ctl, pcost, cache, cond, st)

        if op < L.CONTROL_START:
            op2 = table[ri, L.C_OP2]
            r2 = fl2 = 0
            f = _SRC_FLOAT[op]
            store = op == L.OP_STF or op == L.OP_STI
            a = _source(table, ri, L.C_S1K, f, ea0, ea1, regs, mem, mpages, ctl)
            b = 0
            if not store:
                b = _source(table, ri, L.C_S2K, f, ea0, ea1, regs, mem, mpages, ctl)
            if store:
                r, fl = alu(op, 0, a, st)
            else:
                r, fl = alu(op, a, b, st)
            if op2 != 0:
                f2 = _SRC_FLOAT[op2]
                c = _source(table, ri, L.C_S3K, f2, ea0, ea1, regs, mem, mpages, ctl)
                if op2 == L.OP_STF or op2 == L.OP_STI:
                    r2, fl2 = alu(op2, 0, c, st)
                else:
                    d = _source(table, ri, L.C_S4K, f2, ea0, ea1, regs, mem, mpages, ctl)
                    r2, fl2 = alu(op2, c, d, st)
            if op == L.OP_RPTS:
                ctl[L.K_RPTS] = 1
                regs[_RC] = b
                regs[_RS] = npc
                regs[_RE] = npc
                regs[_ST] |= L.ST_RM
            elif op == L.OP_LDFC or op == L.OP_LDIC:
                if cond[table[ri, L.C_COND], st & 0x7F]:
                    _set_reg(regs, table[ri, L.C_DST], r, op == L.OP_LDFC, ctl)
            else:
                _commit(op, r, fl, table[ri, L.C_DST], table[ri, L.C_S2K], ea0, ea1, regs,
                        mem, mpages, ctl)
                if op2 != 0:
                    _commit(op2, r2, fl2, table[ri, L.C_DST2], table[ri, L.C_S4K], ea0, ea1,
                            regs, mem, mpages, ctl)
        elif op == L.OP_PUSH:
            _push(regs, mem, mpages, regs[table[ri, L.C_DST]] & M32, ctl)
        elif op == L.OP_PUSHF:
            _push(regs, mem, mpages, c3x.stf_k(regs[table[ri, L.C_DST]]), ctl)
        elif op == L.OP_POP:
            v = _pop(regs, mem, mpages, ctl)
            _commit(op, v, alu(op, 0, v, st)[1], table[ri, L.C_DST], 0, 0, 0, regs, mem, mpages,
                    ctl)
        elif op == L.OP_POPF:
            v = c3x.ldf_st(_pop(regs, mem, mpages, ctl))[0]
            _commit(op, v, image_flags(v), table[ri, L.C_DST], 0, 0, 0, regs, mem, mpages, ctl)
        elif op == L.OP_NOP:
            pass
        elif op == L.OP_IDLE:
            regs[_ST] |= L.ST_GIE           # 1 -> GIE, then wait for an interrupt [13, IDLE]
            s = idle_wait(regs, ctl) if timed else L.RUN_IDLE
            if s >= 0:
                n += 1
                pc = npc
                status = s
                break
        elif op == L.OP_IACK:
            _read(mem, mpages, ea0, ctl)    # a dummy read (the IACK pin's cycle)
        elif op == L.OP_RPTB:
            ctl[L.K_RPTS] = 0
            regs[_RS] = npc
            regs[_RE] = table[ri, L.C_TARGET]
            regs[_ST] |= L.ST_RM
        else:
            # branches, calls, returns
            taken = True
            if op == L.OP_BCOND or op == L.OP_CALLCOND or op == L.OP_RETS \
                    or op == L.OP_RETI:
                taken = cond[table[ri, L.C_COND], st & 0x7F] != 0
            elif op == L.OP_DBCOND:
                r_ar = table[ri, L.C_DST]
                low = (regs[r_ar] - 1) & M24          # 24-bit signed, MSBs kept [13-95]
                regs[r_ar] = (regs[r_ar] & ~M24 & M32) | low
                taken = cond[table[ri, L.C_COND], st & 0x7F] != 0 and low < 0x800000
            if taken:
                if op == L.OP_RETS or op == L.OP_RETI:
                    target = _pop(regs, mem, mpages, ctl) & M24
                    if op == L.OP_RETI:
                        regs[_ST] |= L.ST_GIE
                        ctl[L.K_NEXT] = 0
                else:
                    target = table[ri, L.C_TARGET]
                    if target < 0:
                        target = regs[table[ri, L.C_S2V]] & M24
                    if op == L.OP_CALL or op == L.OP_CALLCOND:
                        _push(regs, mem, mpages, npc, ctl)
                if table[ri, L.C_DELAYED]:
                    dn = 4
                    dt = target
                else:
                    if target == pc:
                        n += 1
                        status = L.RUN_SELF
                        break
                    npc = target
        n += 1
        if ctl[L.K_FAULT] >= 0:
            status = L.RUN_FAULT
            break
        if dn > 0:
            dn -= 1
            if dn == 0:
                npc = dt
        elif regs[_ST] & L.ST_RM and pc == regs[_RE] & M24 and npc == pc + 1:
            rc = (regs[_RC] - 1) & M32
            regs[_RC] = rc
            if rc < 0x80000000:
                npc = regs[_RS] & M24
                ctl[L.K_NOFETCH] = ctl[L.K_RPTS]      # an RPTS word is fetched once [§7.1]
            else:
                regs[_ST] &= ~L.ST_RM
        if ctl[L.K_CYCLES] >= ctl[L.K_NEXT]:
            blocked = dn > 0 or (regs[_ST] & L.ST_RM != 0 and ctl[L.K_RPTS] != 0)
            npc, stop = service(regs, mem, mpages, ctl, npc & M24, blocked)
            if ctl[L.K_FAULT] >= 0:
                status = L.RUN_FAULT
                break
            if stop:
                pc = npc & M24
                status = L.RUN_LIMIT
                break
        pc = npc & M24
    ctl[L.K_PC] = pc
    ctl[L.K_DELAY] = dn
    ctl[L.K_DTARGET] = dt
    return status, n


def empty_state():
    """Registers (int64[28]) and the control vector, as at reset (all zero, no fault)."""
    ctl = empty_devices()
    ctl[L.K_FAULT] = -1
    return np.zeros(28, dtype=np.int64), ctl
