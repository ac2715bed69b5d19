"""From a parsed statement to its instruction word: format choice and field packing.

Pass 1 calls :func:`plan` (the mnemonic and the operand kinds choose the format: SPRU031
ch. 10); pass 2 calls the plan's ``emit`` with the program counter and an evaluator for the
expressions, which packs the fields (``encoding`` holds the layouts).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from .encoding import (
    CONDITIONS,
    CONTROL,
    DOUBLE_LOAD,
    DOUBLE_STORE,
    DP,
    EXTENDED,
    G_DIRECT,
    G_IMMEDIATE,
    G_INDIRECT,
    G_REG,
    GENERAL,
    MPY_PARALLEL,
    RC,
    REGISTER_NAMES,
    ROTATES,
    STORE_PARALLEL,
    STORES,
    THREE_OP,
    short_float,
)
from .errors import AsmError
from .expr import Expr
from .operands import Direct, Immediate, Indirect, Operand, Reg

__all__ = ["Insn", "Plan", "Evaluator", "plan", "FLOW_CONTROL"]

# what may not sit in a delayed branch's three slots (SPRU031 §7.2), by plan.control
FLOW_CONTROL = ("branch", "delayed", "repeat", "idle")


class Evaluator(Protocol):
    """Pass 2's expression values."""

    def int(self, expr: Expr) -> int: ...
    def float(self, expr: Expr) -> float: ...


@dataclass(frozen=True)
class Insn:
    """One instruction as written: upper-case mnemonic and operands in source order."""

    mnemonic: str
    operands: tuple[Operand, ...]


@dataclass(frozen=True)
class Plan:
    """The format pass 1 chose: a name, a control class for the delay-slot rule, the packer."""

    form: str
    control: str | None
    emit: Callable[[int, Evaluator], int]


def _reg(op: Operand, cls: str, what: str) -> int:
    if not isinstance(op, Reg):
        raise AsmError(f"{what} must be a register")
    if cls == "F" and op.num not in EXTENDED:
        raise AsmError(f"{what} must be R0-R7, not {REGISTER_NAMES[op.num]}")
    return op.num


def _disp8(op: Indirect, ev: Evaluator) -> int:
    if op.mod >= 8:
        return 0
    d = 1 if op.disp is None else ev.int(op.disp)
    if not 0 <= d <= 255:
        raise AsmError(f"displacement {d} out of range 0..255")
    return d


def _indirect16(op: Indirect, ev: Evaluator) -> int:
    return op.mod << 11 | op.ar << 8 | _disp8(op, ev)


def _indirect8(op: Operand, ev: Evaluator, what: str) -> int:
    """The 8-bit indirect field of the 3-operand and parallel formats (displacement 1 only)."""
    if not isinstance(op, Indirect):
        raise AsmError(f"{what} must be indirect")
    if op.mod < 8 and _disp8(op, ev) != 1:
        raise AsmError(f"{what}: this format's displacement is 1 (or IR0/IR1), not {op.disp.text}")
    return op.mod << 3 | op.ar


def _address(op: Operand, ev: Evaluator) -> int:
    a = ev.int(op.expr)
    if not 0 <= a <= 0xFFFFFF:
        raise AsmError(f"address {a:#x} outside the 24-bit space")
    return a


def _immediate(op: Immediate, kind: str, ev: Evaluator) -> int:
    if kind == "float":
        x = ev.float(op.expr)
        field = short_float(x)
        if field is None:
            raise AsmError(f"{op.expr.text} is not exactly a short float (4-bit exponent, "
                           "11-bit fraction): use a .float word")
        return field
    v = ev.int(op.expr)
    lo, hi = (-0x8000, 0x7FFF) if kind == "int" else (0, 0xFFFF)
    if not lo <= v <= hi:
        raise AsmError(f"immediate {v} out of range {lo}..{hi}")
    return v & 0xFFFF


def _source(op: Operand, spec, ev: Evaluator) -> tuple[int, int]:
    """(G, src16) of the general format's source operand."""
    if isinstance(op, Reg):
        g, field = G_REG, _reg(op, spec.src, "source")
    elif isinstance(op, Direct):
        g, field = G_DIRECT, _address(op, ev) & 0xFFFF
    elif isinstance(op, Indirect):
        g, field = G_INDIRECT, _indirect16(op, ev)
    else:
        if spec.imm is None:
            raise AsmError("no immediate form")
        g, field = G_IMMEDIATE, _immediate(op, spec.imm, ev)
    if g not in spec.modes:
        raise AsmError("addressing mode not allowed here")
    return g, field


def _count(insn: Insn, *allowed: int) -> None:
    if len(insn.operands) not in allowed:
        want = " or ".join(str(n) for n in allowed)
        raise AsmError(f"{insn.mnemonic} takes {want} operand(s), got {len(insn.operands)}")


def _general(insn: Insn) -> Plan:
    """General 2-operand format ``000 op6 G dst src`` (SPRU031 §10)."""
    name, ops = insn.mnemonic, insn.operands
    spec = GENERAL[name]
    base = spec.opcode << 23
    if not spec.modes:                                   # IDLE, SIGI
        _count(insn, 0)
        return Plan("general", "idle" if name == "IDLE" else None, lambda pc, ev: base)
    if name in ("POP", "POPF", "PUSH", "PUSHF") or name in ROTATES:
        _count(insn, 1)
        r = _reg(ops[0], spec.dst, f"{name} register")
        g = G_DIRECT if name not in ROTATES else G_IMMEDIATE
        return Plan("general", None,
                    lambda pc, ev: base | g << 21 | r << 16 | ROTATES.get(name, 0))
    if name in ("NOP", "IACK", "RPTS"):
        _count(insn, 0, 1) if name == "NOP" else _count(insn, 1)
        dst = RC if name == "RPTS" else 0
        ctl = "repeat" if name == "RPTS" else None

        def emit_one(pc, ev):
            if not ops:
                return base
            g, field = _source(ops[0], spec, ev)
            return base | g << 21 | dst << 16 | field
        return Plan("general", ctl, emit_one)
    _count(insn, 2)
    if name in STORES:
        reg_op, mem_op = ops
        if isinstance(mem_op, (Reg, Immediate)):
            raise AsmError(f"{name} stores to memory: the second operand must be @ or *")

        def emit_store(pc, ev):
            g, field = _source(mem_op, spec, ev)
            return base | g << 21 | _reg(reg_op, spec.dst, f"{name} source") << 16 | field
        return Plan("general", None, emit_store)
    src, dst = ops
    if not isinstance(dst, Reg):
        raise AsmError(f"{name}: the destination must be a register")

    def emit(pc, ev):
        g, field = _source(src, spec, ev)
        return base | g << 21 | _reg(dst, spec.dst, "destination") << 16 | field
    return Plan("general", None, emit)


def _three(insn: Insn, name: str) -> Plan:
    """3-operand format ``001 op6 T dst src1 src2``: first operand src2, second src1."""
    opcode, cls, has_dst = THREE_OP[name]
    _count(insn, 3 if has_dst else 2)
    ops = insn.operands
    for op in ops[:2]:
        if isinstance(op, (Direct, Immediate)):
            raise AsmError(f"{name} sources are registers or indirect (*ARn, displacement 1)")

    def field(op, ev, what):
        if isinstance(op, Reg):
            return 0, _reg(op, cls, what)
        return 1, _indirect8(op, ev, what)

    def emit(pc, ev):
        t2, src2 = field(ops[0], ev, "first source")
        t1, src1 = field(ops[1], ev, "second source")
        dst = _reg(ops[2], cls, "destination") if has_dst else 0
        return 1 << 29 | opcode << 23 | (t2 << 1 | t1) << 21 | dst << 16 | src1 << 8 | src2
    return Plan("3-operand", None, emit)


def _page(op: Operand, ev: Evaluator) -> int:
    """LDP's source: "the 8 LSBs of src go to DP" (SPRU031 ch. 13), so a constant is the page.

    ``@expr``, or an expression naming a symbol, is an address: its bits 23-16 are the page.
    """
    if isinstance(op, Direct) or op.expr.symbols():
        return _address(op, ev) >> 16
    page = ev.int(op.expr)
    if not 0 <= page <= 0xFF:
        raise AsmError(f"LDP page {page} out of range 0..255 (write @{op.expr.text} for an "
                       "address)")
    return page


def _split_cond(name: str, prefix: str, delayed: bool = False) -> tuple[int, int] | None:
    """(condition code, delayed bit) if ``name`` is ``prefix`` + condition (+ ``D``)."""
    if not name.startswith(prefix):
        return None
    rest = name[len(prefix):]
    if rest in CONDITIONS or rest == "":
        return CONDITIONS.get(rest, 0), 0
    if delayed and rest.endswith("D") and (rest[:-1] in CONDITIONS or rest == "D"):
        return CONDITIONS.get(rest[:-1], 0), 1
    return None


def _pc_relative(target: Operand, pc: int, delayed: int, ev: Evaluator) -> int:
    disp = ev.int(target.expr) - (pc + (3 if delayed else 1))
    if not -0x8000 <= disp <= 0x7FFF:
        raise AsmError(f"branch displacement {disp} out of range -32768..32767")
    return 1 << 25 | disp & 0xFFFF


def _target(op: Operand, pc: int, delayed: int, ev: Evaluator) -> int:
    """B bit and 16-bit field: a register, or a PC-relative displacement to the target."""
    if isinstance(op, Reg):
        return op.num
    if not isinstance(op, Immediate):
        raise AsmError("branch target must be a register or an address expression")
    return _pc_relative(op, pc, delayed, ev)


def _control(insn: Insn) -> Plan | None:
    """Branches, calls, returns, traps, repeats, LDP and conditional loads (SPRU031 ch. 13)."""
    name, ops = insn.mnemonic, insn.operands
    if name in ("BR", "BRD", "CALL", "RPTB"):
        _count(insn, 1)
        if not isinstance(ops[0], Immediate):
            raise AsmError(f"{name} takes an address")
        ctl = {"BRD": "delayed", "RPTB": "repeat"}.get(name, "branch")
        return Plan("absolute", ctl, lambda pc, ev: CONTROL[name] | _address(ops[0], ev))
    if name == "SWI":
        _count(insn, 0)
        return Plan("control", "branch", lambda pc, ev: CONTROL["SWI"])
    if name == "LDP":
        _count(insn, 1)
        if not isinstance(ops[0], (Immediate, Direct)):
            raise AsmError("LDP takes a page number or an address")
        return Plan("conditional load", None, lambda pc, ev: CONTROL["LDIcond"] | G_IMMEDIATE << 21
                    | DP << 16 | _page(ops[0], ev))
    for prefix in ("RETI", "RETS"):
        cond = _split_cond(name, prefix)
        if cond:
            _count(insn, 0)
            word = CONTROL[prefix + "cond"] | cond[0] << 16
            return Plan("control", "branch", lambda pc, ev: word)
    cond = _split_cond(name, "TRAP")
    if cond:
        _count(insn, 1)

        def emit_trap(pc, ev):
            n = ev.int(ops[0].expr) if isinstance(ops[0], Immediate) else -1
            if not 0 <= n <= 31:
                raise AsmError("TRAP number must be 0..31")
            return CONTROL["TRAPcond"] | cond[0] << 16 | n
        return Plan("control", "branch", emit_trap)
    cond = _split_cond(name, "CALL")
    if cond:
        _count(insn, 1)
        return Plan("control", "branch", lambda pc, ev: CONTROL["CALLcond"] | cond[0] << 16
                    | _target(ops[0], pc, 0, ev))
    cond = _split_cond(name, "DB", delayed=True)
    if cond:
        _count(insn, 2)
        ar = _reg(ops[0], "A", "DB counter")
        if not 8 <= ar <= 15:
            raise AsmError("DB counter must be AR0-AR7")
        c, d = cond
        return Plan("control", "delayed" if d else "branch",
                    lambda pc, ev: CONTROL["DBcond"] | (ar - 8) << 22 | d << 21 | c << 16
                    | _target(ops[1], pc, d, ev))
    cond = _split_cond(name, "B", delayed=True)
    if cond:
        _count(insn, 1)
        c, d = cond
        return Plan("control", "delayed" if d else "branch",
                    lambda pc, ev: CONTROL["Bcond"] | d << 21 | c << 16
                    | _target(ops[0], pc, d, ev))
    for prefix, cls, imm in (("LDF", "F", "float"), ("LDI", "A", "int")):
        cond = _split_cond(name, prefix)
        if cond and name != prefix:
            _count(insn, 2)
            spec = GENERAL[prefix]
            base = CONTROL[prefix + "cond"] | cond[0] << 23
            src, dst = insn.operands

            def emit_load(pc, ev, spec=spec, base=base, src=src, dst=dst, cls=cls):
                g, field = _source(src, spec, ev)
                return base | g << 21 | _reg(dst, cls, "destination") << 16 | field
            return Plan("conditional load", None, emit_load)
    return None


def _missing_three(insn: Insn) -> None:
    """Refuse ``ADDF a, b, c``: the 3-operand form is spelled ``ADDF3`` (SPRU031 ch. 13)."""
    three = insn.mnemonic + "3"
    if three in THREE_OP and len(insn.operands) == (3 if THREE_OP[three][2] else 2) and (
            len(insn.operands) == 3 or isinstance(insn.operands[1], Indirect)):
        raise AsmError(f"{insn.mnemonic} takes 2 operands, a register destination; the "
                       f"3-operand form is {three}")


def plan(insns: tuple[Insn, ...]) -> Plan:
    """Choose the format of one statement (one instruction or a ``||`` pair)."""
    for insn in insns:
        _missing_three(insn)
    if len(insns) == 2:
        return _parallel(*insns)
    insn = insns[0]
    name = insn.mnemonic
    if name in THREE_OP:
        return _three(insn, name)
    if name in GENERAL:
        return _general(insn)
    found = _control(insn)
    if found is None:
        raise AsmError(f"unknown mnemonic {insn.mnemonic!r}")
    return found


def _parallel(a: Insn, b: Insn) -> Plan:
    """The parallel formats (SPRU031 §10, ``||`` pages of ch. 13)."""
    na, nb = a.mnemonic, b.mnemonic
    if na == nb and na in DOUBLE_STORE:
        return _double(a, b, DOUBLE_STORE[na], store=True)
    if na == nb and na in DOUBLE_LOAD:
        return _double(a, b, DOUBLE_LOAD[na], store=False)
    for op, st in ((a, b), (b, a)):
        if op.mnemonic in STORE_PARALLEL and st.mnemonic == STORE_PARALLEL[op.mnemonic].store:
            return _with_store(op, op.mnemonic, st)
    for m, s in ((a, b), (b, a)):
        if (m.mnemonic, s.mnemonic) in MPY_PARALLEL:
            return _mpy_add(m, s, MPY_PARALLEL[m.mnemonic, s.mnemonic])
    raise AsmError(f"illegal parallel pair {na} || {nb}")


def _ext(op: Operand, what: str) -> int:
    return _reg(op, "F", what)


def _double(a: Insn, b: Insn, opcode: int, *, store: bool) -> Plan:
    """STF||STF, STI||STI (reg, mem) and LDF||LDF, LDI||LDI (mem, reg)."""
    for insn in (a, b):
        _count(insn, 2)

    def emit(pc, ev):
        if store:
            (r1, m1), (r2, m2) = a.operands, b.operands
            return (3 << 30 | opcode << 25 | _ext(r1, "store source") << 22
                    | _ext(r2, "store source") << 16 | _indirect8(m2, ev, "store destination") << 8
                    | _indirect8(m1, ev, "store destination"))
        (m1, r1), (m2, r2) = a.operands, b.operands
        return (3 << 30 | opcode << 25 | _ext(r1, "load destination") << 22
                | _ext(r2, "load destination") << 19 | _indirect8(m2, ev, "load source") << 8
                | _indirect8(m1, ev, "load source"))
    return Plan("parallel store", None, emit)


def _with_store(op: Insn, name: str, st: Insn) -> Plan:
    """``op || STF/STI``: ``11 op5 dst1 src1 src3 dst2 src2``."""
    spec = STORE_PARALLEL[name]
    _count(st, 2)
    _count(op, 2 if spec.kind == "unary" else 3)
    if spec.kind == "unary":
        ind, reg = op.operands[0], None
    else:
        x, y = op.operands[:2]
        if isinstance(x, Reg) and isinstance(y, Indirect):
            reg, ind = x, y
        elif isinstance(x, Indirect) and isinstance(y, Reg) and spec.kind == "commutative":
            ind, reg = x, y
        else:
            order = "register first, then indirect" if spec.kind == "ordered" else \
                "one register and one indirect"
            raise AsmError(f"illegal parallel pair {name} || {st.mnemonic}: sources must be "
                           f"{order}")

    def emit(pc, ev):
        src1 = _ext(reg, f"{name} register source") if reg is not None else 0
        return (3 << 30 | spec.opcode << 25 | _ext(op.operands[-1], f"{name} destination") << 22
                | src1 << 19 | _ext(st.operands[0], "store source") << 16
                | _indirect8(st.operands[1], ev, "store destination") << 8
                | _indirect8(ind, ev, f"{name} source"))
    return Plan("parallel store", None, emit)


def _mpy_add(m: Insn, s: Insn, opcode: int) -> Plan:
    """MPYF3 || ADDF3/SUBF3 (and the integer pairs): ``10 op4 P D1 D2 src1..src4``."""
    _count(m, 3)
    _count(s, 3)
    ma, mb, md = m.operands
    sa, sb, sd = s.operands
    mi = (isinstance(ma, Indirect), isinstance(mb, Indirect))
    si = (isinstance(sa, Indirect), isinstance(sb, Indirect))
    if mi == (True, True) and si == (False, False):
        p, slots = 0, {"src4": ma, "src3": mb, "src2": sa, "src1": sb}
    elif mi == (False, False) and si == (True, True):
        p, slots = 2, {"src2": ma, "src1": mb, "src4": sa, "src3": sb}
    elif sum(mi) == 1 and sum(si) == 1:
        m_ind, m_reg = (ma, mb) if mi[0] else (mb, ma)
        if si == (False, True):
            p, slots = 1, {"src3": m_ind, "src1": m_reg, "src2": sa, "src4": sb}
        else:
            p, slots = 3, {"src3": m_ind, "src1": m_reg, "src4": sa, "src2": sb}
    else:
        raise AsmError(f"illegal parallel pair {m.mnemonic} || {s.mnemonic}: the four sources "
                       "must be two registers and two indirect operands")

    def emit(pc, ev):
        d1 = _ext(md, "multiply destination")
        d2 = _ext(sd, "add/subtract destination")
        if d1 not in (0, 1) or d2 not in (2, 3):
            raise AsmError("illegal parallel pair: the multiply writes R0 or R1, the "
                           "add/subtract R2 or R3")
        return (2 << 30 | opcode << 26 | p << 24 | d1 << 23 | (d2 - 2) << 22
                | _ext(slots["src1"], "register source") << 19
                | _ext(slots["src2"], "register source") << 16
                | _indirect8(slots["src3"], ev, "indirect source") << 8
                | _indirect8(slots["src4"], ev, "indirect source"))
    return Plan("parallel multiply", None, emit)
