"""Program words -> the int64 table the simulator runs (layout.py), decoded once.

Fields are read by the formats of SPRU031 ch. 10 with the opcode tables of
``firmware_model.asm.encoding`` (one source of truth with the assembler).  A word is accepted
only if the disassembler prints it as an instruction (so reserved fields are checked by the same
round trip the assembler's tests hold) and the simulator executes that instruction; any other
word decodes to an INVALID row, and ``decode_word`` says why.
"""

from __future__ import annotations

import numpy as np

from dsp.formats import c3x

from ..asm import disassemble
from ..asm import encoding as enc
from . import layout as L
from .pipeline import annotate

__all__ = ["DecodeError", "decode_word", "decode_program"]


class DecodeError(ValueError):
    """A word the simulator cannot execute; the message names the address and the word."""


_UNARY = ("LDF", "LDI", "NEGF", "ABSF", "FIX", "FLOAT", "NORM", "RND", "NOT", "NEGI", "NEGB",
          "ABSI")
_BINARY = ("ADDF", "SUBF", "MPYF", "ADDI", "ADDC", "SUBI", "SUBB", "MPYI", "AND", "ANDN", "OR",
           "XOR", "LSH", "ASH")
_REVERSED = {"SUBRF": "SUBF", "SUBRI": "SUBI", "SUBRB": "SUBB"}    # src - dst
_COMPARES = ("CMPF", "CMPI", "TSTB")
_STACK = ("PUSH", "POP", "PUSHF", "POPF")


def _sext16(v: int) -> int:
    return v - 0x10000 if v & 0x8000 else v


def _base(name: str) -> str:
    """ADDF3 -> ADDF: the 3-operand and parallel forms run the 2-operand operation."""
    return name[:-1] if name.endswith("3") else name


class _Row:
    def __init__(self, word: int):
        self.v = np.zeros(L.NCOLS, dtype=np.int64)
        self.v[[L.C_DST, L.C_DST2, L.C_TARGET, L.C_M0, L.C_M1]] = -1
        self.v[L.C_WORD] = word

    def set(self, **cols):
        for k, val in cols.items():
            self.v[getattr(L, "C_" + k)] = val

    def mem(self, which: int, mode: int, ar: int, disp: int) -> int:
        """Memory operand M0 / M1 -> its slot kind."""
        c = (L.C_M0, L.C_M0AR, L.C_M0D) if which == 0 else (L.C_M1, L.C_M1AR, L.C_M1D)
        self.v[list(c)] = (mode, ar, disp)
        return L.SK_MEM0 if which == 0 else L.SK_MEM1

    def slot(self, n: int, kind: int, value: int = 0):
        self.v[getattr(L, f"C_S{n}K")], self.v[getattr(L, f"C_S{n}V")] = kind, value


def _general_source(row: _Row, spec: enc.GeneralOp, g: int, src: int) -> tuple[int, int]:
    """(slot kind, value) of the general format's src16 [SPRU031 §10.1, G field]."""
    if g == enc.G_REG:
        return L.SK_REG, src & 0x1F
    if g == enc.G_DIRECT:
        return row.mem(0, L.M_DIRECT, 0, src), 0
    if g == enc.G_INDIRECT:
        return row.mem(0, src >> 11, (src >> 8) & 7, src & 0xFF), 0
    if spec.imm == "float":
        return L.SK_IMM, c3x.ldf_imm(src)
    if spec.imm == "int":
        return L.SK_IMM, _sext16(src) & 0xFFFFFFFF
    return L.SK_IMM, src


def _general(row: _Row, w: int) -> None:
    name = enc.GENERAL_BY_OPCODE[(w >> 23) & 0x3F]
    spec = enc.GENERAL[name]
    g, dst, src = (w >> 21) & 3, (w >> 16) & 0x1F, w & 0xFFFF
    if name in ("IDLE", "NOP"):
        row.set(OP=L.OPS[name])
        if name == "NOP" and g == enc.G_INDIRECT:
            _general_source(row, spec, g, src)       # the address update only
        return
    if name in _STACK:
        row.set(OP=L.OPS[name], DST=dst)
        return
    if name == "IACK":                               # a dummy read of its operand
        row.set(OP=L.OP_IACK)
        _general_source(row, spec, g, src)
        return
    kind, value = _general_source(row, spec, g, src)
    if name == "RPTS":
        row.set(OP=L.OP_RPTS)
        row.slot(2, kind, value)
    elif name in _UNARY:
        row.set(OP=L.OPS[name], DST=dst)
        row.slot(2, kind, value)
    elif name in _BINARY or name in _COMPARES:
        row.set(OP=L.OPS[name], DST=-1 if name in _COMPARES else dst)
        row.slot(1, L.SK_REG, dst)
        row.slot(2, kind, value)
    elif name in _REVERSED:
        row.set(OP=L.OPS[_REVERSED[name]], DST=dst)
        row.slot(1, kind, value)
        row.slot(2, L.SK_REG, dst)
    elif name in ("STF", "STI"):
        row.set(OP=L.OPS[name])
        row.slot(1, L.SK_REG, dst)
        row.slot(2, kind, value)
    else:
        raise DecodeError(f"{name} is not executed by the simulator")


def _three(row: _Row, w: int) -> None:
    name = enc.THREE_BY_OPCODE[(w >> 23) & 0x3F]
    base = _base(name)
    if base not in _BINARY and base not in _COMPARES:
        raise DecodeError(f"{name} is not executed by the simulator")
    t, dst, src1, src2 = (w >> 21) & 3, (w >> 16) & 0x1F, (w >> 8) & 0xFF, w & 0xFF
    row.set(OP=L.OPS[base], DST=-1 if base in _COMPARES else dst)
    # src1 (bits 15-8) is M1, src2 (bits 7-0) M0: indirect ones take displacement 1 (§10.2)
    row.slot(1, row.mem(1, src1 >> 3, src1 & 7, 1) if t & 1 else L.SK_REG, 0 if t & 1 else src1)
    row.slot(2, row.mem(0, src2 >> 3, src2 & 7, 1) if t & 2 else L.SK_REG, 0 if t & 2 else src2)


def _conditional_load(row: _Row, w: int) -> None:
    name = "LDI" if w & (1 << 28) else "LDF"
    g, dst, src = (w >> 21) & 3, (w >> 16) & 0x1F, w & 0xFFFF
    row.set(OP=L.OPS[name + "C"], DST=dst, COND=(w >> 23) & 0x1F)
    row.slot(2, *_general_source(row, enc.GENERAL[name], g, src))


def _control(row: _Row, w: int, pc: int) -> None:
    cond, delayed, relative = (w >> 16) & 0x1F, (w >> 21) & 1, (w >> 25) & 1
    c = enc.CONTROL

    def target(delay: int) -> None:
        if relative:
            row.set(TARGET=(pc + (3 if delay else 1) + _sext16(w & 0xFFFF)) & 0xFFFFFF)
        else:
            row.slot(2, L.SK_REG, w & 0x1F)

    top = w & 0xFF000000
    if top in (c["BR"], c["BRD"], c["CALL"], c["RPTB"]):
        op = {c["BR"]: "BR", c["BRD"]: "BR", c["CALL"]: "CALL", c["RPTB"]: "RPTB"}[top]
        row.set(OP=L.OPS[op], TARGET=w & 0xFFFFFF, DELAYED=int(top == c["BRD"]))
        return
    kind = w & 0xFC000000
    if kind == c["Bcond"]:
        row.set(OP=L.OP_BCOND, COND=cond, DELAYED=delayed)
        target(delayed)
    elif kind == c["DBcond"]:
        row.set(OP=L.OP_DBCOND, COND=cond, DELAYED=delayed, DST=8 + ((w >> 22) & 7))
        target(delayed)
    elif kind == c["CALLcond"]:
        row.set(OP=L.OP_CALLCOND, COND=cond)
        target(0)
    elif top == c["RETIcond"]:                              # RETScond: bit 23 set
        row.set(OP=L.OP_RETS if w & (c["RETScond"] ^ c["RETIcond"]) else L.OP_RETI, COND=cond)
    else:
        raise DecodeError("not executed by the simulator")


def _parallel_mpy(row: _Row, w: int) -> None:
    mpy, add = enc.MPY_BY_OPCODE[(w >> 26) & 0xF]
    srcs = {1: (L.SK_REG, (w >> 19) & 7), 2: (L.SK_REG, (w >> 16) & 7),
            3: (row.mem(1, (w >> 11) & 0x1F, (w >> 8) & 7, 1), 0),
            4: (row.mem(0, (w >> 3) & 0x1F, w & 7, 1), 0)}
    (m_a, m_b), (a_a, a_b) = enc.MPY_PARALLEL_OPERANDS[(w >> 24) & 3]
    row.set(OP=L.OPS[_base(mpy)], OP2=L.OPS[_base(add)], DST=(w >> 23) & 1,
            DST2=2 + ((w >> 22) & 1))
    # as written "op x, y, R": the operation is y op x (S1 = y, S2 = x)
    for n, i in zip((1, 2, 3, 4), (m_b, m_a, a_b, a_a)):
        row.slot(n, *srcs[i])


def _parallel_store(row: _Row, w: int) -> None:
    op = (w >> 25) & 0x1F
    r1, r2, r3 = (w >> 22) & 7, (w >> 19) & 7, (w >> 16) & 7
    hi = row.mem(1, (w >> 11) & 0x1F, (w >> 8) & 7, 1)     # dst2 (bits 15-8)
    lo = row.mem(0, (w >> 3) & 0x1F, w & 7, 1)              # src2 (bits 7-0)
    name = enc.DOUBLE_BY_OPCODE.get(op)
    if name in enc.DOUBLE_STORE:                            # STF R1, lo || STF R3, hi
        row.set(OP=L.OPS[name], OP2=L.OPS[name])
        row.slot(1, L.SK_REG, r1)
        row.slot(2, lo)
        row.slot(3, L.SK_REG, r3)
        row.slot(4, hi)
        return
    if name in enc.DOUBLE_LOAD:                             # LDF lo, R1 || LDF hi, R2
        row.set(OP=L.OPS[name], OP2=L.OPS[name], DST=r1, DST2=r2)
        row.slot(2, lo)
        row.slot(4, hi)
        return
    name = enc.STORE_PARALLEL_BY_OPCODE[op]
    spec = enc.STORE_PARALLEL[name]
    row.set(OP=L.OPS[_base(name)], OP2=L.OPS[spec.store], DST=r1)
    if spec.kind == "unary":                                # op lo, R1
        row.slot(2, lo)
    else:                                                   # op R2, lo, R1: lo op R2
        row.slot(1, lo)
        row.slot(2, L.SK_REG, r2)
    row.slot(3, L.SK_REG, r3)                               # || STx R3, hi
    row.slot(4, hi)


def _decode(w: int, pc: int) -> np.ndarray:
    row = _Row(w)
    top = w >> 29
    if top == 0:
        _general(row, w)
    elif top == 1:
        _three(row, w)
    elif top == 2:
        _conditional_load(row, w)
    elif top == 3:
        _control(row, w, pc)
    elif w >> 30 == 2:
        _parallel_mpy(row, w)
    else:
        _parallel_store(row, w)
    annotate(row.v)
    return row.v


def decode_word(word: int, address: int) -> np.ndarray:
    """The table row of ``word`` at ``address``; DecodeError naming both if it cannot run."""
    word &= 0xFFFFFFFF
    text = disassemble(word, address)
    where = f"0x{address:06X}: word 0x{word:08X}"
    if text.startswith(".word"):
        raise DecodeError(f"{where} is not an instruction")
    try:
        return _decode(word, address)
    except DecodeError as e:
        raise DecodeError(f"{where} ({text}): {e}") from None


def decode_program(image: dict[int, int], *, strict: bool = False
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(table, code page map) of a program image {address: word}.

    Rows come in pages of 256 words, ``pages[address >> 8]`` the first row of the page or -1.
    A word that cannot run raises DecodeError with ``strict``, else it is an INVALID row (data
    in a code page is legal until the program jumps there).
    """
    pages = np.full(L.NPAGES, -1, dtype=np.int64)
    used = sorted({a >> L.PAGE_BITS for a in image})
    pages[used] = np.arange(len(used))
    table = np.zeros((len(used) * L.PAGE, L.NCOLS), dtype=np.int64)
    for a, w in image.items():
        at = pages[a >> L.PAGE_BITS] * L.PAGE + (a & (L.PAGE - 1))
        try:
            table[at] = decode_word(w, a)
        except DecodeError:
            if strict:
                raise
            table[at, L.C_WORD] = w & 0xFFFFFFFF
    return table, pages
