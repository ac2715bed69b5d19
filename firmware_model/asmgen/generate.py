"""A traced c3x tape as one TI-syntax program: the rows in order, GUARDs as branches, each END
copying its path's outputs and state and stopping at IDLE.

The program runs one sample: the caller writes the state and input slots, runs from ``start``
to IDLE and reads the outputs (``O`` words), the path taken and the state (its input slots
again: the END copies each path's new state into them, as the interpreter does).
"""

from __future__ import annotations

from dsp.trace.tracer import OPS

from .layout import DataLayout, spec_kind
from .ops import REFUSED, at, emit

__all__ = ["AsmKernel", "GenerateError", "generate"]

NAMES = list(OPS)


class GenerateError(ValueError):
    """The tape holds something the generator does not turn into chip code."""


class AsmKernel:
    """The generated program: ``source``, its word counts and the layout the runner reads."""

    def __init__(self, kernel, source: str, layout: DataLayout, code_words: int):
        self.kernel, self.source, self.layout = kernel, source, layout
        self.code_words, self.data_words = code_words, layout.words
        self.paths = len(kernel.paths)

    @property
    def words(self) -> int:
        return self.code_words + self.data_words


def _hi_needed(kernel, lay) -> set:
    """Value slots whose hi word something reads: every operand read as a register (all but
    LOAD's word and WHERE's, which copies words), outputs, register state; then through WHERE
    and the END's state copies, to a fixed point."""
    tape = kernel.tape
    need = set()
    (_, lov), _ = kernel.output_slots
    need.update(int(s) for s in lov.ravel())
    sv = [int(s) for s in kernel.state_slots[0]]
    kinds = kernel.state_spec
    names = kernel.state_names[0]
    need.update(s for s, n in zip(sv, names) if spec_kind(kinds[n]) == "reg")
    for row in tape:
        name = NAMES[row[0]]
        if name in ("ADD", "SUB", "MUL", "LT"):
            need.update((int(row[2]), int(row[3])))
        elif name in ("NEG", "ABS", "RND", "ISZERO", "FIX", "SPLIT", "SCALE2", "STORE"):
            need.add(int(row[2]))
    while True:
        before = len(need)
        for row in tape:
            if NAMES[row[0]] == "WHERE" and int(row[1]) in need:
                need.update((int(row[3]), int(row[4])))
        for leaf in kernel.leaf_state_slots[0]:
            need.update(int(o) for o, s in zip(leaf, sv) if s in need)
        if len(need) == before:
            return need


def _copy(words_from, words_to) -> list[str]:
    return [line for f, t in zip(words_from, words_to)
            for line in (f"LDI {at(f)}, R0", f"STI R0, {at(t)}")]


def _end(kernel, lay, leaf: int, need) -> list[str]:
    """A path's END: its outputs to the O words, its new state into the state slots (through
    scratch words when a new state slot is another state's old one), the leaf, IDLE."""
    (ov, lov), (oi, loi) = kernel.output_slots
    out = [f"; END of path {leaf}"]
    for j, name in enumerate(ov):
        s = int(lov[leaf, j])
        out += _copy((lay.hi(s), lay.lo(s)), (lay.out_at[name], lay.out_at[name] + 1))
    for j, name in enumerate(oi):
        out += _copy((lay.i(int(loi[leaf, j])),), (lay.out_at[name],))
    src, dst = [], []
    for j, s in enumerate(int(x) for x in kernel.state_slots[0]):
        o = int(kernel.leaf_state_slots[0][leaf, j])
        if o != s:
            pairs = [(lay.hi(o), lay.hi(s))] if s in need else []
            pairs.append((lay.lo(o), lay.lo(s)))
            src += [p[0] for p in pairs]
            dst += [p[1] for p in pairs]
    for j, s in enumerate(int(x) for x in kernel.state_slots[1]):
        o = int(kernel.leaf_state_slots[1][leaf, j])
        if o != s:
            src.append(lay.i(o))
            dst.append(lay.i(s))
    if set(src) & set(dst):
        tmp = list(range(lay.scratch_at, lay.scratch_at + len(src)))
        out += _copy(src, tmp) + _copy(tmp, dst)
    else:
        out += _copy(src, dst)
    return out + [f"LDI {leaf}, R0", f"STI R0, {at(lay.leaf_at)}", "IDLE"]


def generate(kernel) -> AsmKernel:
    """TI-syntax source of ``kernel`` (a :class:`dsp.trace.interp.CompiledKernel` traced for
    c3x): sections ``.text`` (from label ``start``) and ``.data`` (label ``D``)."""
    if kernel.target.name != "c3x":
        raise GenerateError(f"a {kernel.target.name} tape: the generator emits c3x code only")
    lay = DataLayout(kernel)
    need = _hi_needed(kernel, lay)
    targets = {int(r[3]) for r in kernel.tape if NAMES[r[0]] == "GUARD"}
    body = ["\tLDP D"]
    for k, row in enumerate(kernel.tape):
        name = NAMES[row[0]]
        if name in REFUSED:
            raise GenerateError(f"row {k}: {name} is not a c3x primitive (the c3x tracer expands "
                                "the elementary routines into them)")
        code = ([f"LDI {at(lay.i(int(row[2])))}, R0", f"BNZ T{int(row[3])}"]
                if name == "GUARD" else _end(kernel, lay, int(row[2]), need)
                if name == "END" else emit(name, row, lay, need))
        label = f"T{k}" if k in targets else ""
        body.append(f"; {k} {name} {' '.join(str(int(x)) for x in row[1:])}")
        body += [f"{label if j == 0 else ''}\t{line}" for j, line in enumerate(code)]
    code_words = sum(1 for line in body if not line.lstrip().startswith(";"))
    words = lay.initial_words()
    data = [f"D\t.word {', '.join(f'0x{w:X}' for w in words[:8])}"]
    data += [f"\t.word {', '.join(f'0x{w:X}' for w in words[j:j + 8])}"
             for j in range(8, len(words), 8)]
    text = ["\t.text", f"start{body[0]}", *body[1:], "", "\t.data", *data, ""]
    return AsmKernel(kernel, "\n".join(_tab(t) for t in text), lay, code_words)


def _tab(line: str) -> str:
    """Comment lines indented (a label starts in column 1)."""
    return "\t" + line if line.startswith(";") else line
