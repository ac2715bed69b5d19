"""Each tape operation as chip instructions computing its c3x rule (dsp.trace.semantics and
the interpreter's c3x branch, dsp.trace.interp): naive code, operands loaded from their slots
into R0-R5, the result stored back to its slot.

``emit(name, row, lay, hi_needed)`` -> lines of assembly.  ``row`` is the flat tape's row
``(op, out, a, b, c, out2)`` (global slot numbers), ``lay`` the :class:`DataLayout`,
``hi_needed`` the value slots some operation reads as a register.
"""

from __future__ import annotations

__all__ = ["emit", "at", "load_v", "store_v", "FLOAT3", "UNARY", "REFUSED"]

FLOAT3 = {"ADD": "ADDF3", "SUB": "SUBF3", "MUL": "MPYF3"}
UNARY = {"NEG": "NEGF", "ABS": "ABSF", "RND": "RND"}
INT2 = {"ISUB": "SUBI", "IADD": "ADDI"}
# c3x traces the elementary routines through into primitives (dsp.trace.tracer: a target
# without its own routine); an opcode of one would be another format's (float64's libm call)
REFUSED = ("RECIP", "RSQRT", "SQRT", "EXP", "SIN", "COS", "LOG", "ASINH")


def at(offset: int) -> str:
    """The direct operand of the data word ``offset`` (DP holds the section's page)."""
    return f"@D+{offset}"


def load_v(lay, s: int, reg: str) -> list[str]:
    """A value slot's register image into ``reg``: LDF its hi word, LDI its lo word."""
    return [f"LDF {at(lay.hi(s))}, {reg}", f"LDI {at(lay.lo(s))}, {reg}"]


def store_v(lay, reg: str, s: int) -> list[str]:
    """``reg``'s 40 bits to a value slot: STF (hi) and STI (lo)."""
    return [f"STF {reg}, {at(lay.hi(s))}", f"STI {reg}, {at(lay.lo(s))}"]


def _flag(setup: list[str], cond: str, out: str) -> list[str]:
    """An integer slot set to 1 where ``cond`` holds after ``setup``, else 0."""
    return ["LDI 0, R3", *setup, f"LDI{cond} 1, R3", f"STI R3, {out}"]


def _where_words(lay, c_at: str, a: int, b: int, o: int) -> list[str]:
    """o = a where the word at ``c_at`` is nonzero else b: both words copied by LDIcond, so the
    40 bits pass unchanged (sel, LDFcond's rule)."""
    return [f"LDI {at(lay.hi(b))}, R0", f"LDI {at(lay.lo(b))}, R1", f"LDI {c_at}, R2",
            f"LDINZ {at(lay.hi(a))}, R0", f"LDINZ {at(lay.lo(a))}, R1",
            f"STI R0, {at(lay.hi(o))}", f"STI R1, {at(lay.lo(o))}"]


def _scale2(lay, o: int, x: int, n: int) -> list[str]:
    """scale2_c3x: MPYF by the word (clamped n) << 24; n > 127 on a nonzero x saturates to
    the extreme of x's sign (the rule's fix-up, done on the words by LDIcond).  n is compared
    as FLOAT(n) by CMPF (exact): CMPI 127 of n near -2**31 overflows, and the C3x's GT and LT
    read N and Z only."""
    ni, sp, sn = at(lay.i(n)), lay.const_at["satp"], lay.const_at["satn"]
    return [f"LDI {ni}, R0", f"FLOAT {ni}, R5", "CMPF 127.0, R5", "LDIGT 127, R0",
            "CMPF -127.0, R5", "LDILT -128, R0", "LSH 24, R0", f"STI R0, {at(lay.tmp_at)}",
            f"LDF {at(lay.tmp_at)}, R1", *load_v(lay, x, "R2"), "MPYF3 R1, R2, R3",
            *store_v(lay, "R3", o),
            f"LDI {at(sp)}, R0", f"LDI {at(sp + 1)}, R1",
            f"LDI {at(lay.lo(x))}, R2", f"LDILT {at(sn)}, R0", f"LDILT {at(sn + 1)}, R1",
            f"LDF {at(lay.hi(x))}, R2", f"LDIZ {at(lay.hi(o))}, R0", f"LDIZ {at(lay.lo(o))}, R1",
            f"LDI {at(lay.hi(o))}, R2", f"LDI {at(lay.lo(o))}, R3", "CMPF 127.0, R5",
            "LDIGT R0, R2", "LDIGT R1, R3",
            f"STI R2, {at(lay.hi(o))}", f"STI R3, {at(lay.lo(o))}"]


def emit(name: str, row, lay, hi_needed) -> list[str]:
    """The instructions of one tape row (not GUARD or END: the generator branches)."""
    _, o, a, b, c, o2 = (int(x) for x in row)
    def ii(s):
        return at(lay.i(s))

    if name in FLOAT3:
        return [*load_v(lay, a, "R0"), *load_v(lay, b, "R1"), f"{FLOAT3[name]} R1, R0, R2",
                *store_v(lay, "R2", o)]
    if name in UNARY:
        return [*load_v(lay, a, "R0"), f"{UNARY[name]} R0, R1", *store_v(lay, "R1", o)]
    if name == "LOAD":                         # LDF of the word: its lo
        return [f"LDF {at(lay.lo(a))}, R0", *store_v(lay, "R0", o)]
    if name == "STORE":
        out = [*load_v(lay, a, "R0"), f"STF R0, {at(lay.lo(o))}"]
        if o in hi_needed:                     # the word read as a register: lo >> 8
            out += [f"LDI {at(lay.lo(o))}, R1", "LSH -8, R1", f"STI R1, {at(lay.hi(o))}"]
        return out
    if name == "LT":                           # CMPF sets N from a - b
        return _flag([*load_v(lay, a, "R0"), *load_v(lay, b, "R1"), "CMPF R1, R0"], "LT",
                     ii(o))
    if name == "ISZERO":                       # LDF's Z: the exponent is -128
        return _flag([f"LDF {at(lay.hi(a))}, R0"], "Z", ii(o))
    if name == "WHERE":
        return _where_words(lay, ii(a), b, c, o)
    if name == "FIX":
        return [*load_v(lay, a, "R0"), "FIX R0, R1", f"STI R1, {ii(o)}"]
    if name == "FLOAT":
        return [f"FLOAT {ii(a)}, R0", *store_v(lay, "R0", o)]
    if name == "SPLIT":                        # e: ASH of the stored word; m: its 24 LSBs
        return [f"LDI {at(lay.hi(a))}, R0", "ASH -24, R0", f"STI R0, {ii(o2)}",
                f"LDI {at(lay.hi(a))}, R0", "LSH 8, R0", "LSH -8, R0",
                f"STI R0, {at(lay.hi(o))}", f"LDF {at(lay.hi(o))}, R1",
                f"STI R1, {at(lay.lo(o))}"]
    if name == "SCALE2":
        return _scale2(lay, o, a, b)
    if name == "IAND":
        mask = b & 0xFFFFFFFF
        if mask > 0xFFFF:
            raise ValueError(f"IAND mask 0x{mask:X} is not an unsigned 16-bit immediate")
        return [f"LDI {ii(a)}, R0", f"AND {mask}, R0", f"STI R0, {ii(o)}"]
    if name == "ASH":
        if not -31 <= b <= 31:
            raise ValueError(f"ASH count {b} outside -31..31")
        return [f"LDI {ii(a)}, R0", f"ASH {b}, R0", f"STI R0, {ii(o)}"]
    if name in INT2:
        return [f"LDI {ii(a)}, R0", f"{INT2[name]} {ii(b)}, R0", f"STI R0, {ii(o)}"]
    if name == "INEG":
        return [f"NEGI {ii(a)}, R0", f"STI R0, {ii(o)}"]
    if name == "BNOT":
        return _flag([f"LDI {ii(a)}, R0"], "Z", ii(o))
    if name == "BAND":
        return ["LDI 0, R3", f"LDI {ii(a)}, R0", "LDINZ 1, R3", f"LDI {ii(b)}, R0",
                "LDIZ 0, R3", f"STI R3, {ii(o)}"]
    if name == "BOR":
        return ["LDI 0, R3", f"LDI {ii(a)}, R0", "LDINZ 1, R3", f"LDI {ii(b)}, R0",
                "LDINZ 1, R3", f"STI R3, {ii(o)}"]
    raise ValueError(f"no chip code for the tape op {name}")
