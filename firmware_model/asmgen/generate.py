"""A traced c3x tape as one TI-syntax program: the rows in order, GUARDs as branches, each END
copying its path's outputs and state and stopping at IDLE.

The program runs one sample: the caller writes the state and input slots, runs from ``start``
to IDLE and reads the outputs (``O`` words), the path taken and the state (its input slots
again: the END copies each path's new state into them, as the interpreter does).
"""

from __future__ import annotations

import bisect

from dsp.trace.tracer import OPS

from .compact import compact, mnemonic
from .layout import DataLayout, spec_kind
from .ops import LABEL, REFUSED, Emitter, at
from .regs import REGISTERS, Registers

__all__ = ["AsmKernel", "GenerateError", "generate"]

NAMES = list(OPS)


class GenerateError(ValueError):
    """The tape holds something the generator does not turn into chip code."""


class AsmKernel:
    """The generated program: ``source``, its word counts and the layout the runner reads."""

    def __init__(self, kernel, source: str, layout: DataLayout, code_words: int,
                 sections: list[tuple[str, str]], hi_read: frozenset = frozenset()):
        self.kernel, self.source, self.layout = kernel, source, layout
        self.hi_read = hi_read
        """Value slots whose hi word the program reads (:func:`_hi_needed`): a caller writing
        a memory word into an input need not write the hi of one outside it."""
        self.code_words, self.data_words = code_words, layout.words
        self.paths = len(kernel.paths)
        self.sections = sections
        """[(label, section)] in address order: the code from each label to the next (the
        last: to the end of ``.text``) is the named kernel's (``ar.section`` of the trace)."""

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
    stored = {int(row[1]) for row in tape if NAMES[row[0]] == "STORE"}
    need.update(int(s) for s in lov.ravel() if int(s) not in stored)   # a word reads as lo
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


# the value slots each row reads, by field of the row (op, out, a, b, c, out2)
VALUE_READS = {"ADD": (2, 3), "SUB": (2, 3), "MUL": (2, 3), "LT": (2, 3), "NEG": (2,),
               "ABS": (2,), "RND": (2,), "ISZERO": (2,), "FIX": (2,), "SPLIT": (2,),
               "STORE": (2,), "LOAD": (2,), "SCALE2": (2,), "WHERE": (3, 4)}
VALUE_WRITES = {"ADD", "SUB", "MUL", "NEG", "ABS", "RND", "FLOAT", "SPLIT", "STORE", "LOAD",
                "SCALE2", "WHERE"}


def _leaf_values(kernel, leaf: int):
    """(outputs [(slot, O word)], state [(new slot, state slot)]) of a path's value file."""
    (ov, lov), _ = kernel.output_slots
    lay_out = [(int(lov[leaf, j]), name) for j, name in enumerate(ov)]
    state = [(int(kernel.leaf_state_slots[0][leaf, j]), s)
             for j, s in enumerate(int(x) for x in kernel.state_slots[0])]
    return lay_out, state


def _liveness(kernel, lay):
    """({value slot: sorted rows reading it}, {slot: word}: the constants a direct operand
    reads exactly, their image's 8 LSBs zero)."""
    uses: dict[int, list[int]] = {}
    written = set()
    for k, row in enumerate(kernel.tape):
        name = NAMES[row[0]]
        reads = [int(row[f]) for f in VALUE_READS.get(name, ())]
        if name == "END":
            outs, state = _leaf_values(kernel, int(row[2]))
            reads = [s for s, _ in outs] + [o for o, _ in state]
        if name in VALUE_WRITES:
            written.add(int(row[1]))
        for s in reads:
            uses.setdefault(s, []).append(k)
    fixed = set(written) | {int(s) for s in kernel.state_slots[0]} | \
        {int(s) for s in kernel.input_slots[0]}
    shorts = {s: lay.hi(s) for s, r in enumerate(kernel.v0)
              if s not in fixed and int(r) & 0xFF == 0}
    return uses, shorts


def _coalesce(kernel, uses, reach) -> dict[int, int]:
    """{STORE result: state slot} for each STORE whose result every path leaves as a state's
    new value while nothing after the STORE reads the state's old value (no row, no copy at an
    END): the STORE writes the state's words, and the END has nothing to copy."""
    tape, news = kernel.tape, kernel.leaf_state_slots[0]
    sv = [int(x) for x in kernel.state_slots[0]]
    out = {}
    for k, row in enumerate(tape):
        if NAMES[row[0]] != "STORE" or int(row[2]) in sv:
            continue
        o = int(row[1])
        js = [j for j in range(len(sv)) if all(int(news[leaf, j]) == o
                                               for leaf in range(len(news)))]
        if len(js) != 1 or sv[js[0]] == o:
            continue
        s = sv[js[0]]
        read = uses.get(s, [])
        if any(bisect.bisect_left(read, a) < bisect.bisect_right(read, b)
               for a, b in reach(k, after=True)):
            continue
        out[o] = s
    return out


def _fused_selects(kernel, uses) -> dict[int, tuple[int, int, int, int]]:
    """{LOAD row: (WHERE row, cond, a, b)} for a WHERE whose result only that LOAD reads,
    with no store, GUARD or END between them: the LOAD is then LDFZ of b's word and LDFNZ of
    a's (a select of two words, then LDF of the one selected, is LDF of the selected word),
    and the WHERE emits nothing.  ``uses`` gets the LOAD as a reader of a and b."""
    tape, out = kernel.tape, {}
    for k1, row in enumerate(tape):
        if NAMES[row[0]] != "WHERE" or len(uses.get(int(row[1]), [])) != 1:
            continue
        k2 = uses[int(row[1])][0]
        between = {NAMES[r[0]] for r in tape[k1 + 1:k2]}
        if k2 > k1 and NAMES[tape[k2][0]] == "LOAD" and \
                not between & {"STORE", "GUARD", "END"}:
            out[k2] = (k1, int(row[2]), int(row[3]), int(row[4]))
            for s in (int(row[3]), int(row[4])):           # a and b live to the LOAD
                bisect.insort(uses.setdefault(s, []), k2)
    return out


def _reach(tape):
    """reach(k, after=False): the spans (first, last row) of the rows that can run from row k
    on (after it, with ``after``): to its path's END, and from each GUARD's target there."""
    end, ends = len(tape) - 1, [0] * len(tape)
    for k in range(len(tape) - 1, -1, -1):
        end = k if NAMES[tape[k][0]] == "END" else end
        ends[k] = end
    guards = [g for g in range(len(tape)) if NAMES[tape[g][0]] == "GUARD"]
    memo = {}

    def reach(k: int, after: bool = False):
        key = (k, after)
        if key not in memo:
            spans = [(k + after, ends[k])]
            for g in guards[bisect.bisect_left(guards, k):bisect.bisect_right(guards, ends[k])]:
                spans += reach(int(tape[g][3]))
            memo[key] = spans
        return memo[key]
    return reach


def _row_sections(kernel) -> list[str]:
    """The ``ar.section`` each tape row belongs to ('' before the first mark), the rows laid
    out as CompiledKernel lays the paths: each path's ops from where it leaves its parent, then
    its END (which stays in the path's last section)."""
    out = []
    for path, start, _ in kernel.tree:
        name = [""] * len(path.ops)
        for sec, spans in path.section_ops().items():
            for a, b in spans:
                name[a:b] = [sec] * (b - a)
        out += name[start:] + [name[-1] if name else ""]
    return out


def _copy(words_from, words_to, r: str) -> list[str]:
    return [line for f, t in zip(words_from, words_to)
            for line in (f"LDI {at(f)}, {r}", f"STI {r}, {at(t)}")]


def _state_outputs(kernel, need) -> dict[str, int]:
    """{output: state slot} for each value output that every path leaves in the same new-state
    value, whose state slot keeps both words (``need``) or is a memory word (its hi word's
    exponent byte is 0 whatever the code leaves there, so the two words read as the word): it
    is read from the state's words, with no copy of its own (the ISR's window lanes:
    accumulators output every sample)."""
    (ov, lov), _ = kernel.output_slots
    new, sv = kernel.leaf_state_slots[0], [int(x) for x in kernel.state_slots[0]]
    word = [spec_kind(kernel.state_spec[n]) == "word" for n in kernel.state_names[0]]
    out = {}
    for j, name in enumerate(ov):
        same = [{i for i in range(len(sv)) if new[leaf, i] == lov[leaf, j]}
                for leaf in range(len(kernel.paths))]
        common = sorted(set.intersection(*same)) if same else []
        if common and (sv[common[0]] in need or word[common[0]]):
            out[name] = sv[common[0]]
    return out


def _end(kernel, lay, regs, k: int, leaf: int, need, aliased, stop: str) -> list[str]:
    """A path's END: its outputs to the O words (but the ``aliased``, which its state words
    hold), its new state into the state slots (a word once no other copy still reads it,
    cycles through scratch words; registers last), the leaf, ``stop``."""
    (_, _), (oi, loi) = kernel.output_slots
    code = []
    r = regs.scratch(k, code)
    outs, state = _leaf_values(kernel, leaf)
    pairs = [(o, (lay.out_at[n] if o in need else None, lay.out_at[n] + 1))
             for o, n in outs if n not in aliased]
    pairs += [(o, (lay.hi(s), lay.lo(s)) if s in need else (None, lay.lo(s)))
              for o, s in state if o != s]
    for o, s in state:
        if o == s:
            code += regs.to_memory(k, s)
    for o, _ in pairs:                     # a value only in a word: into a register
        if regs.where(o) is None and o in regs.stale:
            code += regs.acquire(k, o)[0]
    src, dst, stores = [], [], []
    for o, (hi, lo) in pairs:
        ro = regs.where(o)
        if ro is not None:
            stores += ([f"STF {ro}, {at(hi)}"] if hi is not None else []) + \
                [f"STI {ro}, {at(lo)}"]
        else:
            src += ([lay.hi(o)] if hi is not None else []) + [lay.lo(o)]
            dst += ([hi] if hi is not None else []) + [lo]
    for j, s in enumerate(int(x) for x in kernel.state_slots[1]):
        o = int(kernel.leaf_state_slots[1][leaf, j])
        if o != s:
            src.append(lay.i(o))
            dst.append(lay.i(s))
    keep = [(f, t) for f, t in zip(src, dst) if f != t]      # a coalesced STORE: in place
    src, dst = [f for f, _ in keep], [t for _, t in keep]
    int_out = [(lay.i(int(loi[leaf, j])), lay.out_at[name]) for j, name in enumerate(oi)]
    code += _copy([f for f, _ in int_out], [t for _, t in int_out], r)
    pending = list(zip(src, dst))
    while pending:                         # a word copied once no other copy reads its target
        reads = {f for f, _ in pending}
        ready = [p for p in pending if p[1] not in reads]
        if not ready:                      # the rest is cycles: through the scratch words
            tmp = list(range(lay.scratch_at, lay.scratch_at + len(pending)))
            code += _copy([f for f, _ in pending], tmp, r) + \
                _copy(tmp, [t for _, t in pending], r)
            break
        code += _copy([f for f, _ in ready], [t for _, t in ready], r)
        pending = [p for p in pending if p not in ready]
    return [f"; END of path {leaf}", *code, *stores, f"LDI {leaf}, {r}",
            f"STI {r}, {at(lay.leaf_at)}", stop]


def generate(kernel, *, stop: str = "IDLE", registers=REGISTERS) -> AsmKernel:
    """TI-syntax source of ``kernel`` (a :class:`dsp.trace.interp.CompiledKernel` traced for
    c3x): sections ``.text`` (from label ``start``) and ``.data`` (label ``D``).  ``stop``
    ends every path: ``IDLE`` for a program run alone, ``RETS`` for one called as a
    subroutine (firmware_model.asmgen.image); ``registers``: the extended-precision
    registers it may use (the image's background program leaves two to the sample ISR)."""
    if kernel.target.name != "c3x":
        raise GenerateError(f"a {kernel.target.name} tape: the generator emits c3x code only")
    lay = DataLayout(kernel)
    need = _hi_needed(kernel, lay)
    aliased = _state_outputs(kernel, need)
    for name, slot in aliased.items():          # read from the state's words
        lay.out_at[name] = lay.hi(slot)
    tape = kernel.tape
    targets = {}
    for k, r in enumerate(tape):
        if NAMES[r[0]] == "GUARD":
            t = int(r[3])
            if t <= k or t in targets or NAMES[tape[t - 1][0]] != "END":
                raise GenerateError(f"row {k}: a GUARD to row {t}, not a path after an END")
            targets[t] = None
    uses, shorts = _liveness(kernel, lay)
    reach = _reach(tape)
    fused = _fused_selects(kernel, uses)
    lay.share = _coalesce(kernel, uses, reach)
    regs = Registers(lay, uses, shorts, reach, registers)
    emitter = Emitter(lay, regs, need, fused)
    deferred = {k1 for k1, _, _, _ in fused.values()}
    body, label = ["\tLDP D"], ""
    row_section, sections = _row_sections(kernel), []
    for k, row in enumerate(tape):
        name = NAMES[row[0]]
        if k == 0 or row_section[k] != row_section[k - 1]:
            sections.append((f"S{k}", row_section[k]))
            body.append(f"S{k}")
        if name in REFUSED:
            raise GenerateError(f"row {k}: {name} is not a c3x primitive (the c3x tracer expands "
                                "the elementary routines into them)")
        if k in targets:                       # the registers as the GUARD left them
            regs.restore(targets[k])
        if k in targets or name in ("GUARD", "END"):
            emitter.flags = None
        if name == "GUARD":
            code = []
            r = regs.scratch(k, code)
            code += [f"LDI {at(lay.i(int(row[2])))}, {r}", f"BNZ T{int(row[3])}"]
            regs.end_row(k)
            targets[int(row[3])] = regs.snapshot()
        elif name == "END":
            code = _end(kernel, lay, regs, k, int(row[2]), need, aliased, stop)
        elif k in deferred:                    # a select its LOAD makes (_fused_selects)
            code = []
        else:
            code = emitter.row(k, name, row)
        regs.end_row(k)
        label = f"T{k}" if k in targets else label      # a LOAD has no code: the next row's
        body.append(f"; {k} {name} {' '.join(str(int(x)) for x in row[1:])}")
        for line in code:
            if line.startswith(LABEL):             # a row's own forward target (SCALE2)
                if label:
                    body.append(label)
                body.append(line[len(LABEL):])
                label = ""
                continue
            body.append(f"{label}\t{line}" if not line.startswith(";") else f"\t{line}")
            label = label if line.startswith(";") else ""
    body, words = compact(kernel, lay, body)
    code_words = sum(1 for line in body if mnemonic(line))
    data = [f"D\t.word {', '.join(f'0x{w:X}' for w in words[:8])}"]
    data += [f"\t.word {', '.join(f'0x{w:X}' for w in words[j:j + 8])}"
             for j in range(8, len(words), 8)]
    text = ["\t.text", f"start{body[0]}", *body[1:], "", "\t.data", *data, ""]
    return AsmKernel(kernel, "\n".join(_tab(t) for t in text), lay, code_words, sections,
                     frozenset(need))


def _tab(line: str) -> str:
    """Comment lines indented (a label starts in column 1)."""
    return "\t" + line if line.startswith(";") else line
