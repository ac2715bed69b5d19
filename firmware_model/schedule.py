"""The modelled schedule: a kernel's instruction stream as a C3x programmer issues it.

An instruction stream (:class:`Instr`, in program order, each naming the values it reads and
writes) becomes instruction words in four passes (docs/firmware.md "Modelled cycles", the
rules from docs/reference/c3x.md §7.2-§7.4):

1. **fold** -- an LDF from on-chip RAM whose every reader can take one more memory operand is
   dropped, the word read by each reader instead (three-operand arithmetic: up to two
   indirect operands, a one-source instruction: one; a store's source is a register).  A load
   from external memory stays a load (its wait states are charged as before).
2. **order** -- a list schedule of the stream's dependency DAG: read after write, write after
   read and write after write on the values; the stores in program order, each after every
   memory read before it (the values name words, not addresses: a store may overwrite any
   word read before it; a word stored and read again is read through the stored value's
   name); PUSH / PUSHF / POP / POPF in program order (one stack); and the status register
   (below).  Of the ready instructions the first of program order issues, or the one of the
   longest path to the end (critical path, so that independent chains -- two reciprocals,
   the probes' updates -- interleave and the next pass finds partners).
3. **pair** -- an instruction and a later one within :data:`WINDOW` instructions issue as one
   parallel word when the pair is one of the C3x's parallel forms (:data:`PAIRS`), the later
   one reads nothing the first or the instructions between them write (the two read their
   operands in the same cycle), no instruction between them reads what it writes, no store
   between them when it is a store, the word has at most two memory operands, every memory
   operand of the word is on chip (the external bus serves one access per cycle, §7.3), and
   the move keeps the status register's rule.
4. **loops** -- a run of at least :data:`MIN_TRIPS` repetitions of the same words, or of
   exactly one of the tables' counts in a kernel that loops over them (the
   longest body of up to :data:`MAX_BODY` words: an RPTB body runs from the 64-word
   instruction cache, §7.4; loops do not nest) is a repeat loop: RPTS for a one-word body,
   RPTB for a longer one, 4 cycles of setup once (§7.1), the body's words per trip.

:func:`schedule` runs the passes in program order, then once more in critical-path order with
the loops the first run found kept as they are (each loop's instructions in their order, the
code between two loops reordered between them: reordering must not unroll what the firmware
loops -- the recall over the tables' counts, fixed code from MIN_TRIPS trips), and keeps the
schedule of fewer cycles.

**The status register.**  The C3x has one ST; its condition flags are written by every
instruction with a register destination (LDF and LDI included: N, Z) and by the compares
(CMPF, CMPI, TSTB) (docs/arithmetic-c3x.md "Status bits": written only for a destination in
R0-R7 or by a compare), and not by the stores, PUSH / PUSHF, or the conditional loads
LDFcond / LDIcond, which read them and leave ST as it is (TI SPRU031 ch. 13, the LDFcond and
LDIcond pages: every status bit unaffected; several conditional loads may follow one
compare).  A conditional load reads the flags of its condition's producer (the instruction
writing its first source: a CMPF, or an AND testing a parity), so no flag-setting
instruction may issue between the two.  The
order pass issues a compare that only conditional loads read beside them (at the first that
is ready); when a later one finds ST holding other flags, the compare issues again (one more
word: the firmware compares again, as its traced program reuses a condition after other
flag-setting work); a producer other instructions read too is held until the other operands
of its conditional loads are ready where it can be; and the ready conditional loads of the
condition ST holds issue first.  The pair pass never moves a flag setter between a producer
and its conditional load, nor pairs a producer of read flags with another flag setter.  A
conditional load whose condition no flag setter of the stream writes is not constrained (none
in the firmware's streams).  The traced conditions that combine compares (``c1 & c2``: six of
the keyphasor's selects) charge nothing and pass their last operand through
(:func:`traced_stream`), so their one conditional load reads that compare's flags; the chip
takes a conditional load per condition (not modelled: the kernels charge one).

The kernels have data-independent control flow (conditional loads, no branches), so the only
flow control is the loops' setup; the model keeps no register allocation (the parallel forms'
register-only operands are assumed to fit in R0-R7) and no pipeline stalls (§7.3).
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

from dsp.trace.tracer import SIGNATURES
from firmware_model.cycles import OP_COSTS, cycles_of

__all__ = ["Instr", "Schedule", "schedule", "fold", "order", "pair", "loops", "sets_flags",
           "PAIRS", "WINDOW", "MIN_TRIPS", "MAX_BODY", "ONCHIP", "EXTERNAL", "traced_stream",
           "traced"]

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
_STORES = frozenset({"STF", "STI"})
_STACK = frozenset({"PUSH", "PUSHF", "POP", "POPF"})
_CONDITIONAL = frozenset({"LDFcond", "LDIcond"})
_COMPARES = frozenset({"CMPF", "CMPI", "TSTB"})
_FLAGS_KEPT = _STORES | _CONDITIONAL | {"PUSH", "PUSHF", "NOP"}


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


def sets_flags(op: str) -> bool:
    """Whether instruction ``op`` writes ST's condition flags: every instruction with a register
    destination and the compares do; stores, PUSH / PUSHF and the conditional loads do not
    (module docstring, "The status register")."""
    return op not in _FLAGS_KEPT


def _producers(stream: Sequence[Instr]) -> list:
    """For each conditional load of ``stream``, the index of the flag-setting instruction that
    writes its condition (its first source) before it, else None (a condition no flag setter of
    the stream writes is not constrained); None for every other instruction."""
    writer: dict = {}
    out = [None] * len(stream)
    for k, ins in enumerate(stream):
        if ins.op in _CONDITIONAL and ins.src:
            p = writer.get(ins.src[0])
            out[k] = p if p is not None and sets_flags(stream[p].op) else None
        for v in ins.dst:
            writer[v] = k
    return out


def _pure(stream: Sequence[Instr], producer: list) -> set:
    """The compares whose results only conditional loads read, as their condition: issued at
    their readers (:func:`order`), not on their own."""
    cond_readers: dict = {}
    for k, p in enumerate(producer):
        if p is not None:
            cond_readers.setdefault(p, set()).add(k)
    other = {v for k, ins in enumerate(stream) for j, v in enumerate(ins.src)
             if not (j == 0 and producer[k] is not None)}
    return {p for p in cond_readers
            if stream[p].op in _COMPARES and not set(stream[p].dst) & other}


def _dag(stream: Sequence[Instr], producer: list, pure: set) -> list[set]:
    """The predecessors of every instruction of ``stream`` but the pure compares: read after
    write, write after read, write after write on the values (a conditional load also reads its
    compare's sources, since the compare issues -- again -- beside it); the stores in program
    order, each after every earlier memory read (the words are values, not addresses: a store
    may overwrite any word read before it); the stack operations in program order."""
    preds: list[set] = [set() for _ in stream]
    last_w: dict = {}
    readers: dict = {}
    last_store = last_stack = None
    mem_reads: list = []
    for k, ins in enumerate(stream):
        if k in pure:
            continue
        src = list(ins.src)
        if producer[k] is not None:
            p = stream[producer[k]]
            src = (src[1:] if producer[k] in pure else src) + list(p.src)
        ps = preds[k]
        ps.update(last_w[v] for v in src if v in last_w)
        for v in ins.dst:
            if v in last_w:
                ps.add(last_w[v])
            ps.update(readers.get(v, ()))
        if ins.op in _STORES:
            ps.update(mem_reads + ([last_store] if last_store is not None else []))
            mem_reads, last_store = [], k
        elif ins.op in _LOADS or ins.mem:
            mem_reads.append(k)
        if ins.op in _STACK:
            ps.update([last_stack] if last_stack is not None else [])
            last_stack = k
        for v in src:
            readers.setdefault(v, []).append(k)
        for v in ins.dst:
            last_w[v], readers[v] = k, []
        ps.discard(k)
    return preds


def _sink(producer: list, pure: set, preds: list[set], groups: list) -> None:
    """A flag setter whose result other instructions read too (not pure) issues after the
    other operands of its conditional loads that do not depend on it (in its group): its
    flags then still hold at the loads, with no second issue.  (An edge w -> p closes no
    cycle: w is not a descendant of p, counting the edges added before.)"""
    succs: dict = {}
    for k, ps in enumerate(preds):
        for p in ps:
            succs.setdefault(p, []).append(k)
    for k, p in enumerate(producer):
        if p is None or p in pure:
            continue
        late = {w for w in preds[k] if w > p and groups[w] == groups[p]} \
            - _descendants(succs, p)
        preds[p] |= late
        for w in late:
            succs.setdefault(w, []).append(p)


def _descendants(succs: dict, start: int) -> set:
    """The instructions that depend on ``start`` (through ``succs``)."""
    seen, todo = set(), [start]
    while todo:
        for s in succs.get(todo.pop(), ()):
            if s not in seen:
                seen.add(s)
                todo.append(s)
    return seen


def _heights(preds: list[set], nodes: list, succs: list[list]) -> list[int]:
    """Each instruction's longest path to the end of the stream (instructions, itself included):
    the critical-path priority, over a topological order (the sink edges run against program
    order)."""
    waiting = {k: len(preds[k]) for k in nodes}
    topo = [k for k in nodes if not waiting[k]]
    for k in topo:
        for s in succs[k]:
            waiting[s] -= 1
            if not waiting[s]:
                topo.append(s)
    if len(topo) != len(nodes):
        raise RuntimeError("schedule.order: a dependency cycle")
    h = [1] * len(preds)
    for k in reversed(topo):
        for s in succs[k]:
            h[k] = max(h[k], h[s] + 1)
    return h


def order(stream: Sequence[Instr], critical: bool = True, groups: Sequence | None = None,
          fixed: frozenset = frozenset()) -> list[int]:
    """Pass 2: the issue order of ``stream`` as indices into it (module docstring): a list
    schedule of its dependency DAG, the ready instruction of the longest path to the end first
    (``critical``; else the earliest in program order), the conditional loads of the condition
    ST holds before anything else; a conditional load whose condition ST does not hold issues
    after its compare -- a pure compare's first issue, or again (one more word).  ``groups``
    (nondecreasing, one per instruction): each group issues after the one before it, the
    instructions of a group in ``fixed`` in their order (a repeat loop's body, kept)."""
    stream = list(stream)
    groups = list(groups) if groups is not None else [0] * len(stream)
    producer = _producers(stream)
    pure = _pure(stream, producer)
    preds = _dag(stream, producer, pure)
    nodes = [k for k in range(len(stream)) if k not in pure]
    for j, k in zip(nodes, nodes[1:]):
        if groups[j] == groups[k] and groups[k] in fixed:
            preds[k].add(j)
    _sink(producer, pure, preds, groups)
    succs: list[list] = [[] for _ in stream]
    for k in nodes:
        for p in preds[k]:
            succs[p].append(k)
    height = _heights(preds, nodes, succs)
    key = (lambda k: (-height[k], k)) if critical else (lambda k: (k,))    # noqa: E731
    waiting = [len(ps) for ps in preds]
    left = Counter(groups[k] for k in nodes)          # instructions of each group to issue
    parked: dict = {}                                  # group -> its ready instructions
    ready: list = []
    held: dict = {}                    # producer -> keys of its ready conditional loads
    out, flags, now, last = [], None, min(left, default=0), max(left, default=0)

    def release(k):
        if groups[k] > now:
            parked.setdefault(groups[k], []).append(k)
            return
        heapq.heappush(ready, key(k))
        if producer[k] is not None:
            heapq.heappush(held.setdefault(producer[k], []), key(k))

    for k in nodes:
        if not waiting[k]:
            release(k)
    issued: set = set()
    while ready:
        queue = held.get(flags) or ready
        k = heapq.heappop(queue)[-1]
        if k in issued:
            continue
        issued.add(k)
        p = producer[k]
        if p is not None and flags != p:
            out.append(p)              # the compare (again) beside its conditional load
            flags = p
        out.append(k)
        if sets_flags(stream[k].op):
            flags = k
        for s in succs[k]:
            waiting[s] -= 1
            if not waiting[s]:
                release(s)
        left[groups[k]] -= 1
        while not left[now] and now < last:
            now += 1
            for j in parked.pop(now, ()):
                release(j)
    if len(issued) != len(nodes):
        raise RuntimeError("schedule.order: an instruction waits for a later group")
    return out


def _pairable(a: Instr, b: Instr) -> str | None:
    """The parallel word of ``a`` and ``b`` (either order) if its operand rules hold."""
    for x, y in ((a, b), (b, a)):
        if (x.op, y.op) in PAIRS:
            mem = x.mem + y.mem
            if len(mem) <= 2 and all(m == ONCHIP for m in mem):
                return f"{x.op}||{y.op}"
    return None


def _flag_spans(stream: Sequence[Instr]) -> tuple[list, set]:
    """Where ST is held in an issue order: ``hold[p]`` when position p lies between a flag
    setter and a later conditional load that reads its condition, and the positions of those
    setters (the status register, module docstring)."""
    hold = [0] * (len(stream) + 1)
    read, last = set(), None
    for q, ins in enumerate(stream):
        if ins.op in _CONDITIONAL and last is not None and ins.src \
                and ins.src[0] in stream[last].dst:
            hold[last + 1] += 1
            hold[q] -= 1
            read.add(last)
        if sets_flags(ins.op):
            last = q
    for p in range(1, len(hold)):
        hold[p] += hold[p - 1]
    return [h > 0 for h in hold[:-1]], read


def pair(stream: Sequence[Instr]) -> list[str]:
    """Pass 3: greedy pairing in issue order (module docstring); returns the words."""
    return _pairing(stream)[0]


def _pairing(stream: Sequence[Instr], groups: Sequence | None = None) \
        -> tuple[list[str], list[int]]:
    """:func:`pair`'s words and the word each instruction of ``stream`` issues in; with
    ``groups`` (one per instruction) no word joins two groups (a loop's body pairs within)."""
    todo = list(stream)
    hold, read_flags = _flag_spans(todo)
    placed = [False] * len(todo)
    words, at = [], [0] * len(todo)
    for i, a in enumerate(todo):
        if placed[i]:
            continue
        placed[i], at[i] = True, len(words)
        written = set(a.dst)          # values written by a and the instructions it passes
        read = set()                  # values read by the instructions between
        setter = store = False        # a flag setter / a store between
        word = a.op
        for j in range(i + 1, min(len(todo), i + 1 + WINDOW)):
            if placed[j]:
                continue
            b = todo[j]
            if groups is not None and groups[j] != groups[i]:
                break
            name = _pairable(a, b)
            flags_ok = not sets_flags(b.op) or not (hold[i] or i in read_flags
                                                     or (j in read_flags and setter))
            if name and flags_ok and not (b.op in _STORES and store) \
                    and not written & set(b.src) and not read & set(b.dst) \
                    and not set(a.src) & set(b.dst):
                placed[j], at[j], word = True, len(words), name
                break
            written |= set(b.dst)
            read |= set(b.src)
            setter |= sets_flags(b.op)
            store |= b.op in _STORES
        words.append(word)
    return words, at


def loops(words: Sequence[str], counts: frozenset = frozenset()) -> list[tuple[int, int, int]]:
    """Pass 4: the repeat loops of a word sequence, (start, body, trips), left to right: at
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
    """The modelled schedule of ``stream`` (module docstring): fold; order in program order,
    pair, loops; then the critical-path order between the loops found (each loop's body kept),
    pair, loops -- the schedule of fewer cycles (the first on a tie).  ``counts``: the tables'
    loop counts."""
    folded = fold(list(stream))
    first = order(folded, critical=False)
    words, at = _pairing([folded[k] for k in first])
    best = Schedule(words, loops(words, counts))
    seq, groups, fixed = _regions(first, at, best.loops)
    issue = order([folded[k] for k in seq], True, groups, fixed)
    words = _pairing([folded[seq[k]] for k in issue], [groups[k] for k in issue])[0]
    other = Schedule(words, loops(words, counts))
    return other if other.cycles < best.cycles else best


def _regions(first: Sequence[int], at: Sequence[int], found: Sequence) -> tuple:
    """The instructions of an issue order (``first``, indices; ``at`` the word of each) in
    word order, each once, with their groups: the straight code before loop i is group 2 i,
    loop i (``found``: (start word, body, trips)) group 2 i + 1, a fixed group."""
    def group(w):
        for i, (start, body, trips) in enumerate(found):
            if w < start:
                return 2 * i
            if w < start + body * trips:
                return 2 * i + 1
        return 2 * len(found)

    seq, groups, seen = [], [], set()
    for q in sorted(range(len(first)), key=lambda q: (at[q], q)):
        if first[q] not in seen:
            seen.add(first[q])
            seq.append(first[q])
            groups.append(group(at[q]))
    return seq, groups, frozenset(2 * i + 1 for i in range(len(found)))


def traced_stream(path, spans, mem: str, expand=None, const_mem: str | None = None,
                  lit_mem: str | None = None) -> tuple[list[Instr], Counter]:
    """The instruction stream of a traced path's ops in ``spans`` ((start, end) op indices:
    dsp.trace.tracer.Path.section_ops); and the mnemonics the ops charged.

    Each op becomes the instructions of its charged mnemonics (``path.op_mix``; ``expand`` maps
    a mix to single words, e.g. accounting.expand for float64's routine pseudo-ops), chained in
    order when there are several.  Ops that charged nothing (the host's conditions, a restart)
    pass their last operand through and load nothing.

    Memory operands are attributed to the array they touch (docs/firmware.md "Modelled
    cycles"): the loads and stores of the kernel's own words (a traced LOAD / STORE: its state
    or scratch) are in memory of kind ``mem``; a read of a memory word folded into the pool
    (``path.word_reads``: a load of a concrete word, the SONFIN tables' words) is a load from
    ``const_mem``, a read of the code's literal constants (``ar.const``: the routines'
    coefficients, the cap) one from ``lit_mem`` (both default ``mem``: every kernel but the
    recall has its constants and its data in one home array).  An on-chip constant is a load
    at every read (folded where the reader has room, docs/reference/c3x.md §7.2).  An external
    one is loaded once, at its first read, and kept in a register for the others (an external
    operand folds into nothing and pairs with nothing, §7.3, so the load is a word of its own
    either way).  That is exact for a word read once -- the recall's table words (offset,
    scale, c, 1/w, a0, the terms: each read once per call) -- and for a constant read again
    it assumes a free register; the reads beyond the first are not lost: :func:`traced`
    leaves them to be priced alone (one LDF each, with the bus cycles the ledger charges
    every read).
    """
    const_mem = mem if const_mem is None else const_mem
    lit_mem = mem if lit_mem is None else lit_mem
    out: list[Instr] = []
    charged: Counter = Counter()
    alias: dict = {}
    fresh = iter(range(1 << 62))

    def val(file, slot, word):
        if slot >= 0 or file != "v":
            return alias.get((file, slot), (file, slot))
        kind = const_mem if word else lit_mem
        key = (file, slot, kind)
        if kind == ONCHIP or key not in alias:
            alias[key] = ("t", next(fresh))
            out.append(Instr("LDF", (alias[key],), (), (kind,)))
        return alias[key]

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
            words = path.word_reads.get(k, ())
            src = tuple(val(f, s, j in words) for j, (f, s) in enumerate(zip(ins_k, ins)))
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
           before: Sequence[Instr] = (), const_mem: str | None = None,
           lit_mem: str | None = None) -> tuple[Counter, Schedule]:
    """(base, schedule) of a traced section whose calls charge ``counts``: ``base`` the part of
    the counts the schedule replaces -- its ops' mnemonics, those of the instructions
    ``before`` it (a stream the section's calls also charge) and the constant loads (as many
    as the counts charge beyond the ops, at most one per constant read) -- so a call charging
    ``counts`` costs ``schedule.cycles + cycles_of(counts - base)``.  ``mem`` / ``const_mem`` /
    ``lit_mem``: where the section's own words / the memory words it reads / its literal
    constants are (:func:`traced_stream`)."""
    stream, charged = traced_stream(path, spans, mem, expand, const_mem, lit_mem)
    const = lambda i: i.op == "LDF" and not i.src                  # noqa: E731 (a constant read)
    stream = list(before) + stream
    charged = charged + Counter(i.op for i in before if not const(i))
    reads = sum(map(const, stream))
    extra = min(counts.get("LDF", 0) - charged["LDF"], reads)
    base = charged + Counter({"LDF": max(0, extra)})
    return +base, schedule(stream, trips)
