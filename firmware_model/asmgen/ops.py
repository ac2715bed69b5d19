"""Each tape operation as chip instructions computing its c3x rule (dsp.trace.semantics and
the interpreter's c3x branch, dsp.trace.interp), with value slots held in R0-R7 between rows
(:class:`firmware_model.asmgen.regs.Registers`: where each value is, what an eviction stores).

The value rows (ADD, SUB, MUL, NEG, ABS, RND, LT, ISZERO, FIX, FLOAT, WHERE, SCALE2, SPLIT)
read their operands from registers, or straight from memory where the operand is a
single-precision word (a constant whose image has 8 zero LSBs, a LOAD's word) and the form
takes a direct operand, and leave a value result in a register (SPLIT's m in its hi word).
LOAD emits nothing (its result is read from the word); STORE writes the word from a register;
the integer rows work on their words through scratch registers.

``Emitter(lay, regs, hi_needed).row(k, name, row)`` -> lines of assembly.  ``row`` is the flat
tape's row ``(op, out, a, b, c, out2)`` (global slot numbers), ``lay`` the
:class:`DataLayout`, ``hi_needed`` the value slots some operation reads as a register.
"""

from __future__ import annotations

from ..asm.encoding import CONDITIONS

__all__ = ["Emitter", "at", "FLOAT3", "UNARY", "REFUSED", "LABEL"]

LABEL = "="
"""A line the emitter returns as ``=name`` is the label ``name`` on a line of its own."""

FLOAT3 = {"ADD": "ADDF3", "SUB": "SUBF3", "MUL": "MPYF3"}
FLOAT2 = {"ADD": "ADDF", "SUB": "SUBF", "MUL": "MPYF"}       # Rn op= @x; SUBRF: Rn = @x - Rn
UNARY = {"NEG": "NEGF", "ABS": "ABSF", "RND": "RND"}
INT2 = {"ISUB": "SUBI", "IADD": "ADDI"}
# c3x traces the elementary routines through into primitives (dsp.trace.tracer: a target
# without its own routine); an opcode of one would be another format's (float64's libm call)
REFUSED = ("RECIP", "RSQRT", "SQRT", "EXP", "SIN", "COS", "LOG", "ASINH")
# instructions that leave ST's flags: stores and conditional loads [SPRU031 ch. 13]
FLAG_KEEPERS = {"STF", "STI"} | {f"LD{t}{c}" for t in "FI" for c in CONDITIONS}


def at(offset: int) -> str:
    """The direct operand of the data word ``offset`` (DP holds the section's page)."""
    return f"@D+{offset}"


def _flag(setup: list[str], cond: str, out: str, r: str) -> list[str]:
    """An integer slot set to 1 where ``cond`` holds after ``setup``, else 0 (in ``r``)."""
    return [f"LDI 0, {r}", *setup, f"LDI{cond} 1, {r}", f"STI {r}, {out}"]


class Emitter:
    """The rows' instructions, keeping value slots in registers (``regs``) between them."""

    def __init__(self, lay, regs, hi_needed, fused: dict | None = None):
        self.lay, self.regs, self.need = lay, regs, hi_needed
        self.fused = fused or {}
        """{LOAD row: (WHERE row, cond, a, b)}: selects made by their LOAD (generate)."""
        self.flags: int | None = None
        """The integer slot whose value ST's flags hold (an ``LDI`` of its word and nothing
        since that sets flags), or None."""
        self._slot_of = {at(lay.i(s)): s for s in range(lay.ni)}     # operand -> integer slot

    def ii(self, s: int) -> str:
        return at(self.lay.i(s))

    def row(self, k: int, name: str, row) -> list[str]:
        """The instructions of one tape row (not GUARD or END: the generator branches, and
        sets :attr:`flags` to None)."""
        code = self._row(k, name, row)
        self.flags = self._flags_after_all(code)
        return code

    def _flags_after(self, line: str, flags: int | None) -> int | None:
        """What the flags hold after ``line``: a store or a conditional load keeps them, an
        ``LDI`` of an integer slot's word sets them to that slot, anything else to None."""
        op, *operands = line.split()
        if op in FLAG_KEEPERS:
            return flags
        if op == "LDI":
            return self._slot_of.get(operands[0].rstrip(","))
        return None

    def _flags_after_all(self, code: list[str]) -> int | None:
        flags = self.flags
        for line in code:
            flags = self._flags_after(line, flags)
        return flags

    def _test(self, k: int, code: list[str], cond: int) -> list[str]:
        """``LDI`` of ``cond`` into a scratch register, unless the flags hold it after
        ``code``."""
        if self._flags_after_all(code) == cond:
            return []
        test = []
        rt = self.regs.scratch(k, test)
        return [*test, f"LDI {self.ii(cond)}, {rt}"]

    def _row(self, k: int, name: str, row) -> list[str]:
        _, o, a, b, c, o2 = (int(x) for x in row)
        rg, lay, ii = self.regs, self.lay, self.ii
        if name in FLOAT3:
            return self._binary(k, name, o, a, b)
        if name in UNARY:
            code, src = rg.source(k, a)
            rg.release_dead(k)
            rd = rg.result(k, o, code)
            return [*code, f"{UNARY[name]} {src}, {rd}"]
        if name == "FLOAT":
            code = []
            rd = rg.result(k, o, code)
            return [*code, f"FLOAT {ii(a)}, {rd}"]
        if name == "LOAD" and k in self.fused:
            return self._load_select(k, o, *self.fused[k][1:])
        if name == "LOAD":                     # the word, read where it is used (LDF's image)
            code = rg.to_memory(k, a) + rg.before_write(k, o)
            rg.alias(o, lay.lo(a))
            return code
        if name == "LT":                       # CMPF sets N from a - b
            code, ra = rg.acquire(k, a)
            code2, src = rg.source(k, b)
            rt = rg.scratch(k, code2)
            return [*code, *code2, *_flag([f"CMPF {src}, {ra}"], "LT", ii(o), rt)]
        if name == "ISZERO":                   # LDF's Z: the exponent is -128
            code, ra = [], rg.where(a)
            if ra is None:
                ra = rg.scratch(k, code)
                test = f"LDF {at(rg.hi_word(a))}, {ra}"
            else:
                test = f"LDF {ra}, {ra}"
            rt = rg.scratch(k, code)
            return [*code, *_flag([test], "Z", ii(o), rt)]
        if name == "FIX":
            code, src = rg.source(k, a)
            rt = rg.scratch(k, code)
            return [*code, f"FIX {src}, {rt}", f"STI {rt}, {ii(o)}"]
        if name == "STORE":
            code, ra = rg.acquire(k, a)
            code += rg.before_write(k, o)
            out = [*code, f"STF {ra}, {at(lay.lo(o))}"]
            if o in self.need:                 # the word read as a register: lo >> 8
                rt = rg.scratch(k, out)
                out += [f"LDI {at(lay.lo(o))}, {rt}", f"LSH -8, {rt}",
                        f"STI {rt}, {at(lay.hi(o))}"]
            rg.in_memory(o)
            return out
        if name == "WHERE":                    # LDFcond copies the 40 bits (sel)
            return self._where(k, o, a, b, c)
        if name == "SPLIT":                    # e: ASH of the stored word; m: its 24 LSBs
            return self._split(k, o, o2, a)
        if name == "SCALE2":
            return self._scale2(k, o, a, b)
        return self._integer(k, name, o, a, b)

    def _split(self, k: int, o: int, e: int, a: int) -> list[str]:
        """split_c3x from a's stored word (its hi word, or STF of its register): e by ASH,
        m = LDF of its 24 LSBs (the word XOR e << 24), left in o's hi word and read from
        there."""
        rg, lay = self.regs, self.lay
        code = rg.before_write(k, o)
        ra = rg.where(a)
        if ra is None and a in rg.stale:
            more, ra = rg.acquire(k, a)
            code += more
        r = rg.scratch(k, code)
        word = at(lay.hi(a))
        if ra is not None:
            word = at(lay.tmp_at)
            code.append(f"STF {ra}, {word}")
        rg.alias(o, lay.hi(o))
        return code + [f"LDI {word}, {r}", f"ASH -24, {r}", f"STI {r}, {self.ii(e)}",
                       f"LSH 24, {r}", f"XOR {word}, {r}",      # the word's 24 LSBs
                       f"STI {r}, {at(lay.hi(o))}"]

    def _scale2(self, k: int, o: int, x: int, n: int) -> list[str]:
        """scale2_c3x: MPYF by the word (clamped n) << 24; n > 127 on a nonzero x saturates to
        the extreme of x's sign (the rule's fix-up, by LDFcond on registers), branched around
        (BLED, the product in its delay slots) when n <= 127.  n is compared
        as FLOAT(n) by CMPF (exact): CMPI 127 of n near -2**31 overflows, and the C3x's GT and
        LT read N and Z only."""
        rg, lay = self.regs, self.lay
        code, rx = rg.acquire(k, x)
        r0, r1, r2, r5 = (rg.scratch(k, code) for _ in range(4))
        rd = rg.result(k, o, code)
        ni, tmp, sp, sn = self.ii(n), at(lay.tmp_at), lay.const_at["satp"], lay.const_at["satn"]
        return [*code, f"LDI {ni}, {r0}", f"FLOAT {ni}, {r5}", f"CMPF 127.0, {r5}",
                f"LDIGT 127, {r0}", f"CMPF -127.0, {r5}", f"LDILT -128, {r0}", f"LSH 24, {r0}",
                f"STI {r0}, {tmp}", f"CMPF 127.0, {r5}", f"BLED Q{k}",   # n <= 127: done
                f"LDF {tmp}, {r1}", f"MPYF3 {r1}, {rx}, {rd}",          # the delay slots
                f"LDF {at(sp)}, {r0}",
                f"LDI {at(sp + 1)}, {r0}",                    # n > 127: the fix-up
                f"LDF {at(sn)}, {r1}", f"LDI {at(sn + 1)}, {r1}",
                f"LDI {rx}, {r2}", f"LDFLT {r1}, {r0}",          # N: x's sign
                f"LDF {rx}, {r2}", f"LDFZ {rd}, {r0}",           # Z: x is zero
                f"CMPF 127.0, {r5}", f"LDFGT {r0}, {rd}", f"{LABEL}Q{k}"]

    def _where(self, k: int, o: int, cond: int, a: int, b: int) -> list[str]:
        """o = a where cond else b: LDI of cond (none when the flags hold it already), then
        LDFZ of b into o's register (b's own register when it dies here; LDFZ, LDIZ of its
        two words when it is in no register) and LDFNZ of a.  Conditional loads leave the
        flags, so a run of selects on one condition tests it once."""
        rg, lay = self.regs, self.lay
        code, sa = rg.source(k, a)
        rb = rg.where(b)
        if rb is None and b in rg.stale and b not in rg.words:
            raise RuntimeError(f"slot {b} is read before any row computes it")
        if rb is not None and a != b and rg.dies(k, b) and rb != rg.where(a):
            rd, copy = rg.result(k, o, code, rb), []
        else:
            word = rg.words.get(b)
            rd = rg.result(k, o, code)
            copy = [f"LDFZ {rb}, {rd}"] if rb is not None else \
                [f"LDFZ {at(word)}, {rd}"] if word is not None else \
                [f"LDFZ {at(lay.hi(b))}, {rd}", f"LDIZ {at(lay.lo(b))}, {rd}"]
        return [*code, *self._test(k, code, cond), *copy, f"LDFNZ {sa}, {rd}"]

    def _load_select(self, k: int, o: int, cond: int, a: int, b: int) -> list[str]:
        """o = LDF of a's word where cond else of b's (a LOAD of a WHERE): both into their
        words, LDI of cond (unless the flags hold it), LDFZ of b's word, LDFNZ of a's."""
        rg, lay = self.regs, self.lay
        code = rg.to_memory(k, a) + rg.to_memory(k, b)
        rd = rg.result(k, o, code)
        return [*code, *self._test(k, code, cond), f"LDFZ {at(lay.lo(b))}, {rd}",
                f"LDFNZ {at(lay.lo(a))}, {rd}"]

    def _binary(self, k: int, name: str, o: int, a: int, b: int) -> list[str]:
        """ADD, SUB, MUL: the 3-operand form on registers, or the 2-operand form on a
        register that dies here and a single-precision word (ADDF and MPYF commute), or on two
        such words: the first loaded into the result's register."""
        rg = self.regs
        code = []
        ra, rb = rg.where(a), rg.where(b)
        wa, wb = rg.short(a), rg.short(b)
        if ra is None and rb is None and wa is not None and wb is not None and a != b:
            rg.release_dead(k)                 # two words: one loaded into the result, the
            rd = rg.result(k, o, code)         # other its direct operand (both stay words)
            return [*code, f"LDF {at(wa)}, {rd}", f"{FLOAT2[name]} {at(wb)}, {rd}"]
        if ra is None and rb is None:          # one into a register: one without a word
            if a == b or wb is not None or wa is None:
                code, ra = rg.acquire(k, a)
                rb = ra if a == b else None
            else:
                code, rb = rg.acquire(k, b)
        if ra is None or rb is None:
            reg, other, word = (ra, b, wb) if ra is not None else (rb, a, wa)
            if word is not None and rg.dies(k, a if reg == ra else b):
                rg.release_dead(k)
                rg.result(k, o, code, reg)
                op = FLOAT2[name] if name != "SUB" or reg == ra else "SUBRF"
                return [*code, f"{op} {at(word)}, {reg}"]
            more, r = rg.acquire(k, other)     # its word or its two words into a register
            ra, rb = (reg, r) if other == b else (r, reg)
            code += more
        rg.release_dead(k)
        rd = rg.result(k, o, code)
        return [*code, f"{FLOAT3[name]} {rb}, {ra}, {rd}"]

    def _integer(self, k: int, name: str, o: int, a: int, b: int) -> list[str]:
        """The integer rows: words in memory, through scratch registers."""
        ii, code = self.ii, []
        r0 = self.regs.scratch(k, code)
        if name == "IAND":
            mask = b & 0xFFFFFFFF
            if mask > 0xFFFF:
                raise ValueError(f"IAND mask 0x{mask:X} is not an unsigned 16-bit immediate")
            return code + [f"LDI {ii(a)}, {r0}", f"AND {mask}, {r0}", f"STI {r0}, {ii(o)}"]
        if name == "ASH":
            if not -31 <= b <= 31:
                raise ValueError(f"ASH count {b} outside -31..31")
            return code + [f"LDI {ii(a)}, {r0}", f"ASH {b}, {r0}", f"STI {r0}, {ii(o)}"]
        if name in INT2:
            return code + [f"LDI {ii(a)}, {r0}", f"{INT2[name]} {ii(b)}, {r0}",
                           f"STI {r0}, {ii(o)}"]
        if name == "INEG":
            return code + [f"NEGI {ii(a)}, {r0}", f"STI {r0}, {ii(o)}"]
        if name not in ("BNOT", "BAND", "BOR"):
            raise ValueError(f"no chip code for the tape op {name}")
        r3 = self.regs.scratch(k, code)
        if name == "BNOT":
            return code + _flag([f"LDI {ii(a)}, {r0}"], "Z", ii(o), r3)
        second = "LDIZ 0" if name == "BAND" else "LDINZ 1"
        return code + [f"LDI 0, {r3}", f"LDI {ii(a)}, {r0}", f"LDINZ 1, {r3}",
                       f"LDI {ii(b)}, {r0}", f"{second}, {r3}", f"STI {r3}, {ii(o)}"]
