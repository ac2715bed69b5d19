"""Instruction word -> TI-syntax text that assembles back to the same word.

Each format of SPRU031 ch. 10 is decoded by its fields; the text is then re-assembled and, if
it does not give the word back (an unassigned opcode, a reserved field that is not zero, a
short float that is not canonical), the word is printed as ``.word 0x...`` instead.
"""

from __future__ import annotations

from . import encoding as enc
from .assembler import assemble_statement
from .errors import AsmError
from .operands import indirect_text

__all__ = ["disassemble"]

def _sext16(v: int) -> int:
    return v - 0x10000 if v & 0x8000 else v


def _ind16(field: int) -> str:
    return indirect_text(field >> 11, (field >> 8) & 7, field & 0xFF)


def _ind8(field: int) -> str:
    return indirect_text(field >> 3, field & 7, 1)


def _op8(field: int, indirect: int) -> str:
    return _ind8(field) if indirect else enc.REGISTER_NAMES[field] if field < 28 else "?"


def _cond(code: int) -> str:
    return enc.CONDITION_NAMES.get(code, "?")


def _number(x: float) -> str:
    return repr(float(x))


def _src(spec, g: int, src: int) -> str:
    if g == enc.G_REG:
        return enc.REGISTER_NAMES[src & 0x1F] if src < 28 else "?"
    if g == enc.G_DIRECT:
        return f"@0x{src:04X}"
    if g == enc.G_INDIRECT:
        return _ind16(src)
    if spec.imm == "float":
        return _number(enc.short_float_value(src))
    return str(_sext16(src) if spec.imm == "int" else src)


def _general(w: int) -> str:
    name = enc.GENERAL_BY_OPCODE.get((w >> 23) & 0x3F)
    if name is None:
        raise AsmError("unassigned opcode")
    spec = enc.GENERAL[name]
    g, dst, src = (w >> 21) & 3, (w >> 16) & 0x1F, w & 0xFFFF
    if not spec.modes:
        return name
    if name in ("POP", "POPF", "PUSH", "PUSHF") or name in enc.ROTATES:
        return f"{name} {enc.REGISTER_NAMES[dst]}"
    if name == "NOP" and g == enc.G_REG and src == 0:
        return "NOP"
    if name in ("NOP", "IACK", "RPTS"):
        return f"{name} {_src(spec, g, src)}"
    if name in enc.STORES:
        return f"{name} {enc.REGISTER_NAMES[dst]}, {_src(spec, g, src)}"
    return f"{name} {_src(spec, g, src)}, {enc.REGISTER_NAMES[dst]}"


def _three(w: int) -> str:
    name = enc.THREE_BY_OPCODE.get((w >> 23) & 0x3F)
    if name is None:
        raise AsmError("unassigned opcode")
    t = (w >> 21) & 3
    ops = [_op8(w & 0xFF, t & 2), _op8((w >> 8) & 0xFF, t & 1)]
    if enc.THREE_OP[name][2]:
        ops.append(enc.REGISTER_NAMES[(w >> 16) & 0x1F])
    return f"{name} {', '.join(ops)}"


def _control(w: int, pc: int) -> str:
    cond = (w >> 16) & 0x1F

    def target(delayed: int) -> str:
        if not w & (1 << 25):
            return enc.REGISTER_NAMES[w & 0x1F]
        return f"0x{pc + (3 if delayed else 1) + _sext16(w & 0xFFFF):X}"

    top = w >> 24
    if top in (0x60, 0x61, 0x62, 0x64):
        name = {0x60: "BR", 0x61: "BRD", 0x62: "CALL", 0x64: "RPTB"}[top]
        return f"{name} 0x{w & 0xFFFFFF:06X}"
    if w == 0x66000000:
        return "SWI"
    kind = w >> 26
    d = (w >> 21) & 1
    if kind == 0x1A:
        return f"B{_cond(cond)}{'D' if d else ''} {target(d)}"
    if kind == 0x1B:
        return f"DB{_cond(cond)}{'D' if d else ''} AR{(w >> 22) & 7}, {target(d)}"
    if kind == 0x1C:
        return f"CALL{_cond(cond)} {target(0)}"
    if kind == 0x1D:
        return f"TRAP{_cond(cond)} {w & 0x1F}"
    if kind == 0x1E:
        return f"{'RETS' if w & (1 << 23) else 'RETI'}{_cond(cond)}"
    raise AsmError("unassigned control word")


def _conditional_load(w: int) -> str:
    name = "LDI" if w & (1 << 28) else "LDF"
    cond, g, dst, src = (w >> 23) & 0x1F, (w >> 21) & 3, (w >> 16) & 0x1F, w & 0xFFFF
    if name == "LDI" and cond == 0 and g == enc.G_IMMEDIATE and dst == 0x10 and src <= 0xFF:
        return f"LDP @0x{src << 16:06X}"
    return f"{name}{_cond(cond)} {_src(enc.GENERAL[name], g, src)}, {enc.REGISTER_NAMES[dst]}"


def _parallel_store(w: int) -> str:
    op = (w >> 25) & 0x1F
    r1, r2, r3 = (w >> 22) & 7, (w >> 19) & 7, (w >> 16) & 7
    hi, lo = _ind8((w >> 8) & 0xFF), _ind8(w & 0xFF)
    if op in enc.DOUBLE_BY_OPCODE:
        name = enc.DOUBLE_BY_OPCODE[op]
        if name in enc.DOUBLE_STORE:
            return f"{name} R{r1}, {lo} || {name} R{r3}, {hi}"
        return f"{name} {lo}, R{r1} || {name} {hi}, R{r2}"
    name = enc.STORE_PARALLEL_BY_OPCODE.get(op)
    if name is None:
        raise AsmError("unassigned opcode")
    spec = enc.STORE_PARALLEL[name]
    first = (f"{name} {lo}, R{r1}" if spec.kind == "unary"
             else f"{name} R{r2}, {lo}, R{r1}")
    return f"{first} || {spec.store} R{r3}, {hi}"


def _parallel_mpy(w: int) -> str:
    mpy, add = enc.MPY_BY_OPCODE[(w >> 26) & 0xF]
    p, d1, d2 = (w >> 24) & 3, (w >> 23) & 1, 2 + ((w >> 22) & 1)
    src = {1: f"R{(w >> 19) & 7}", 2: f"R{(w >> 16) & 7}",
           3: _ind8((w >> 8) & 0xFF), 4: _ind8(w & 0xFF)}
    m_ops, a_ops = ([src[i] for i in pair] for pair in enc.MPY_PARALLEL_OPERANDS[p])
    return (f"{mpy} {m_ops[0]}, {m_ops[1]}, R{d1} || "
            f"{add} {a_ops[0]}, {a_ops[1]}, R{d2}")


def _decode(w: int, pc: int) -> str:
    top = w >> 29
    if top == 0:
        return _general(w)
    if top == 1:
        return _three(w)
    if top == 2:
        return _conditional_load(w)
    if top == 3:
        return _control(w, pc)
    if w >> 30 == 2:
        return _parallel_mpy(w)
    return _parallel_store(w)


def disassemble(word: int, address: int = 0) -> str:
    """TI text for ``word`` at ``address`` (PC-relative targets are printed absolute)."""
    word &= 0xFFFFFFFF
    try:
        text = _decode(word, address)
        if assemble_statement(text, address) == word:
            return text
    except (AsmError, IndexError, KeyError):
        pass
    return f".word 0x{word:08X}"
