"""The modelled schedule: a kernel's instruction stream as a C3x programmer issues it.

An instruction stream (:class:`Instr`, in program order, each naming the values it reads and
writes) becomes instruction words in three passes (docs/firmware.md "Modelled cycles", the
rules from docs/reference/c3x.md §7.2-§7.4):

1. **fold** -- an LDF from on-chip RAM whose every reader can take one more memory operand is
   dropped, the word read by each reader instead (three-operand arithmetic: up to two
   indirect operands, a one-source instruction: one; a store's source is a register).  A load
   from external memory stays a load (its wait states are charged as before).
2. **pair** -- an instruction and a later one within :data:`WINDOW` instructions issue as one
   parallel word when the pair is one of the C3x's parallel forms (:data:`PAIRS`), the later
   one reads nothing the first or the instructions between them write (the two read their
   operands in the same cycle), no instruction between them reads what it writes, the word has
   at most two memory operands, and every memory operand of the word is on chip (the external
   bus serves one access per cycle, §7.3).
3. **loops** -- a run of at least :data:`MIN_TRIPS` repetitions of the same words, or of
   exactly one of the tables' counts in a kernel that loops over them (the
   longest body of up to :data:`MAX_BODY` words: an RPTB body runs from the 64-word
   instruction cache, §7.4; loops do not nest) is a repeat loop: RPTS for a one-word body,
   RPTB for a longer one, 4 cycles of setup once (§7.1), the body's words per trip.

The kernels have data-independent control flow (conditional loads, no branches), so the only
flow control is the loops' setup; the model keeps no register allocation (the parallel forms'
register-only operands are assumed to fit in R0-R7) and no pipeline stalls (§7.3).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

from dsp.trace import SIGNATURES
from firmware_model.cycles import OP_COSTS, cycles_of

__all__ = ["Instr", "Schedule", "schedule", "fold", "pair", "loops", "PAIRS", "WINDOW",
           "MIN_TRIPS", "MAX_BODY", "ONCHIP", "EXTERNAL", "traced_stream", "traced"]

ONCHIP, EXTERNAL = "onchip", "external"
PAIRS = frozenset(tuple(m.split("||")) for m in OP_COSTS if "||" in m)
"""(first, second) mnemonics of the parallel words the cost table prices (§7.2)."""
WINDOW = 16          # how far ahead a partner is looked for (instructions)
MIN_TRIPS = 5        # trips from which fixed code is a repeat loop (d = 4 loops stay straight)
MAX_BODY = 64        # the longest loop body (words): what the 64-word cache holds
_BINARY = frozenset({"ADDF", "SUBF", "MPYF", "CMPF", "ADDI", "SUBI", "MPYI", "CMPI", "AND", "OR",
                     "XOR"})
_UNARY = frozenset({"NEGF", "ABSF", "FIX", "FLOAT", "RND", "NORM", "NEGI", "ABSI", "LDFcond",
                    "LDIcond", "ASH", "LSH"})
_LOADS = frozenset({"LDF", "LDI"})


@dataclass(frozen=True)
class Instr:
    """One C3x instruction of a stream.

    ``op``: its mnemonic (a single word of cycles.OP_COSTS); ``src`` / ``dst``: the values it
    reads / writes (any hashable names); ``mem``: where each of its memory operands is
    (ONCHIP or EXTERNAL; a load's source, a store's destination, a folded operand).
    """

    op: str
    dst: tuple = ()
    src: tuple = ()
    mem: tuple = ()


@dataclass
class Schedule:
    """The words of a schedule and its loops: ``words`` the issued words in order (a parallel
    word is 'A||B'), ``loops`` (start word, body length, trips) of each repeat loop."""

    words: list
    loops: list = field(default_factory=list)

    @property
    def mix(self) -> Counter:
        """The schedule as an instruction-word mix (repeat setups as RPTS / RPTB)."""
        out = Counter(self.words)
        for _, body, _ in self.loops:
            out["RPTS" if body == 1 else "RPTB"] += 1
        return out

    @property
    def cycles(self) -> int:
        """Cycles of the schedule (cycles.OP_COSTS)."""
        return cycles_of(self.mix)


def _room(ins: Instr) -> int:
    """Memory operands ``ins`` can still take."""
    limit = 2 if ins.op in _BINARY else 1 if ins.op in _UNARY else 0
    return limit - len(ins.mem)


def fold(stream: Sequence[Instr]) -> list[Instr]:
    """Pass 1: on-chip loads folded into their readers (module docstring)."""
    out = list(stream)
    readers: dict = {}
    for k, ins in enumerate(out):
        for v in ins.src:
            readers.setdefault(v, []).append(k)
    keep = [True] * len(out)
    for k, ins in enumerate(out):
        if ins.op not in _LOADS or ins.mem != (ONCHIP,) or len(ins.dst) != 1:
            continue
        users = readers.get(ins.dst[0], [])
        if not users or any(_room(out[u]) < out[u].src.count(ins.dst[0]) for u in users):
            continue
        for u in users:
            n = out[u].src.count(ins.dst[0])
            out[u] = replace(out[u], src=tuple(s for s in out[u].src if s != ins.dst[0]),
                             mem=out[u].mem + (ONCHIP,) * n)
        keep[k] = False
    return [ins for ins, k in zip(out, keep) if k]


def _pairable(a: Instr, b: Instr) -> str | None:
    """The parallel word of ``a`` and ``b`` (either order) if its operand rules hold."""
    for x, y in ((a, b), (b, a)):
        if (x.op, y.op) in PAIRS:
            mem = x.mem + y.mem
            if len(mem) <= 2 and all(m == ONCHIP for m in mem):
                return f"{x.op}||{y.op}"
    return None


def pair(stream: Sequence[Instr]) -> list[str]:
    """Pass 2: greedy pairing in program order (module docstring); returns the words."""
    todo = list(stream)
    placed = [False] * len(todo)
    words = []
    for i, a in enumerate(todo):
        if placed[i]:
            continue
        placed[i] = True
        written = set(a.dst)          # values written by a and the instructions it passes
        read = set()                  # values read by the instructions between
        word = a.op
        for j in range(i + 1, min(len(todo), i + 1 + WINDOW)):
            if placed[j]:
                continue
            b = todo[j]
            name = _pairable(a, b)
            if name and not written & set(b.src) and not read & set(b.dst) \
                    and not set(a.src) & set(b.dst):
                placed[j], word = True, name
                break
            written |= set(b.dst)
            read |= set(b.src)
        words.append(word)
    return words


def loops(words: Sequence[str], counts: frozenset = frozenset()) -> list[tuple[int, int, int]]:
    """Pass 3: the repeat loops of a word sequence, (start, body, trips), left to right: at
    each point the body (at most MAX_BODY words) repeated MIN_TRIPS times or more, or exactly
    a count of ``counts`` (2 or more; the tables' loop counts), that covers
    the most words, the shortest such -- the outer loop; an RPTB does not nest, so what
    repeats inside its body stays straight-line."""
    out, i, n = [], 0, len(words)
    while i < n:
        best = (0, 0, 0)                          # (words covered, -body, trips)
        for body in range(1, min(MAX_BODY, (n - i) // 2) + 1):
            trips = 1
            while i + (trips + 1) * body <= n and \
                    words[i + trips * body:i + (trips + 1) * body] == words[i:i + body]:
                trips += 1
            if trips >= MIN_TRIPS or (trips >= 2 and trips in counts):
                best = max(best, (body * trips, -body, trips))
        if best[0]:
            out.append((i, -best[1], best[2]))
            i += best[0]
        else:
            i += 1
    return out


def schedule(stream: Iterable[Instr], counts: frozenset = frozenset()) -> Schedule:
    """The modelled schedule of ``stream``: fold, pair, loops (``counts``: the tables')."""
    words = pair(fold(list(stream)))
    return Schedule(words, loops(words, counts))


def traced_stream(path, spans, mem: str, expand=None) -> tuple[list[Instr], Counter]:
    """The instruction stream of a traced path's ops in ``spans`` ((start, end) op indices:
    dsp.trace.Path.section_ops), its loads and stores in memory of kind ``mem``; and the
    mnemonics the ops charged.

    Each op becomes the instructions of its charged mnemonics (``path.op_mix``; ``expand`` maps
    a mix to single words, e.g. accounting.expand for float64's routine pseudo-ops), chained in
    order when there are several.  A constant of the value file is a load from ``mem`` at
    every read when on chip (folded where the reader has room), once and kept in a register
    when external.  Ops that charged nothing (the host's
    conditions, a restart) pass their last operand through and load nothing.
    """
    out: list[Instr] = []
    charged: Counter = Counter()
    alias: dict = {}
    fresh = iter(range(1 << 62))

    def val(file, slot):
        key = (file, slot)
        if slot < 0 and file == "v" and (mem == ONCHIP or key not in alias):
            alias[key] = ("t", next(fresh))
            out.append(Instr("LDF", (alias[key],), (), (mem,)))
        return alias.get(key, key)

    for start, end in spans:
        for k in range(start, end):
            name, outs, ins, _ = path.ops[k]
            if name in ("GUARD", "END"):
                continue
            outs_k, ins_k = SIGNATURES[name]
            dst = tuple((f, s) for f, s in zip(outs_k, outs))
            mix = path.op_mix.get(k)
            if not mix:                 # passes its last operand through: loads nothing
                last = (ins_k[-1], ins[-1]) if ins else None
                for d in dst:
                    alias[d] = alias.get(last, last) if last else d
                continue
            src = tuple(val(f, s) for f, s in zip(ins_k, ins))
            mix = expand(mix) if expand else mix
            charged.update(mix)
            ops = [m for m, n in mix.items() for _ in range(n)]
            for j, op in enumerate(ops):
                d = dst if j == len(ops) - 1 else (("t", next(fresh)),)
                m = (mem,) if op in ("LDF", "LDI", "STF", "STI") and len(ops) == 1 else ()
                out.append(Instr(op, d, src, m))
                src = d
    return out, charged


def traced(path, spans, counts, mem: str, expand=None, trips: frozenset = frozenset(),
           before: Sequence[Instr] = ()) -> tuple[Counter, Schedule]:
    """(base, schedule) of a traced section whose calls charge ``counts``: ``base`` the part of
    the counts the schedule replaces -- its ops' mnemonics, those of the instructions
    ``before`` it (a stream the section's calls also charge) and the constant loads (as many
    as the counts charge beyond the ops, at most one per constant read) -- so a call charging
    ``counts`` costs ``schedule.cycles + cycles_of(counts - base)``."""
    stream, charged = traced_stream(path, spans, mem, expand)
    const = lambda i: i.op == "LDF" and not i.src                  # noqa: E731 (a constant read)
    stream = list(before) + stream
    charged = charged + Counter(i.op for i in before if not const(i))
    reads = sum(map(const, stream))
    extra = min(counts.get("LDF", 0) - charged["LDF"], reads)
    base = charged + Counter({"LDF": max(0, extra)})
    return +base, schedule(stream, trips)
