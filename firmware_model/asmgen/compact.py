"""The data section packed: only the words the code or the runner touches, and one word for
several temporaries whose lives do not overlap (docs/asmgen.md "Data memory").

The generator gives every slot its own words (layout.DataLayout); most of them are never
touched -- a value that stays in registers needs none.  The words the runner reads or writes
(state, inputs, outputs, the path word) and those with an initial value (the tape's constant
pool, the generator's constants) keep a word each.  Every other word is a temporary of one
run: it is written (STF, STI) before anything reads it, so its life is the span of the program
text from its first to its last reference.  The program runs its text forward (a GUARD jumps
forward, every path ends at IDLE), so along any run a temporary is live only inside that span;
temporaries with disjoint spans share a word (a linear scan, the first free word).  A store
to a temporary that nothing reads is dropped.
"""

from __future__ import annotations

import re

__all__ = ["compact", "mnemonic"]

_REF = re.compile(r"@D\+(\d+)")
_WRITES = ("STF", "STI")


def _pinned(kernel, lay) -> set[int]:
    """Offsets with a word of their own: what the runner touches or has an initial value."""
    pool_v, pool_i = len(kernel.pool.values["v"]), len(kernel.pool.values["i"])
    out = {lay.leaf_at}
    for s in range(pool_v):
        out.update((lay.hi(s), lay.lo(s)))
    out.update(lay.i(s) for s in range(pool_i))
    for slots in (kernel.state_slots, kernel.input_slots):
        for s in (int(x) for x in slots[0]):
            out.update((lay.hi(s), lay.lo(s)))
        out.update(lay.i(int(s)) for s in slots[1])
    (ov, _), (oi, _) = kernel.output_slots
    for name in ov:
        out.update((lay.out_at[name], lay.out_at[name] + 1))
    out.update(lay.out_at[name] for name in oi)
    for at in lay.const_at.values():
        out.update((at, at + 1))
    return out


def mnemonic(line: str) -> str:
    """The first word past a line's label ('' on a label alone or a comment)."""
    if line.lstrip().startswith(";"):
        return ""
    words = line.split()[0 if line[:1].isspace() else 1:]          # past a label
    return words[0] if words else ""


def _dead_stores(lines: list[str], pinned: set[int]) -> list[str]:
    """The lines without the stores to temporaries nothing reads (a value stored as its two
    words of which one is read, a spill never loaded back); a label stays on a line of its
    own."""
    read = {int(m.group(1)) for line in lines if mnemonic(line) not in _WRITES
            for m in _REF.finditer(line)}
    out = []
    for line in lines:
        refs = [int(m.group(1)) for m in _REF.finditer(line)]
        if mnemonic(line) in _WRITES and refs and all(w not in read and w not in pinned
                                                       for w in refs):
            if not line[:1].isspace():
                out.append(line.split()[0])
            continue
        out.append(line)
    return out


def _share(spans: dict[int, tuple[int, int]]) -> dict[int, int]:
    """{temporary: shared word} by a linear scan in order of first reference: the first word
    whose last temporary's span ended before this one's begins."""
    free_at: list[int] = []              # per shared word: the line after which it is free
    out = {}
    for w in sorted(spans, key=lambda w: spans[w][0]):
        a, b = spans[w]
        j = next((j for j, end in enumerate(free_at) if end < a), None)
        if j is None:
            j = len(free_at)
            free_at.append(0)
        free_at[j] = b
        out[w] = j
    return out


def compact(kernel, lay, lines: list[str]) -> tuple[list[str], list[int]]:
    """(the code lines without dead stores, their ``@D+n`` operands renumbered; the packed
    section's initial words); sets ``lay.remap`` {old offset: new offset} for the runner."""
    pinned = _pinned(kernel, lay)
    lines = _dead_stores(lines, pinned)
    first, last, first_is_write = {}, {}, {}
    for n, line in enumerate(lines):
        for m in _REF.finditer(line):
            w = int(m.group(1))
            if w not in first:
                first[w] = n
                first_is_write[w] = mnemonic(line) in _WRITES
            last[w] = n
    pinned |= {w for w in first if not first_is_write[w]}   # read first: keep its own word
    remap = {}
    for w in sorted(pinned):
        remap[w] = len(remap)
    base = len(remap)
    shared = _share({w: (first[w], last[w]) for w in first if w not in pinned})
    remap.update({w: base + j for w, j in shared.items()})
    words = lay.initial_words()
    data = [0] * (base + max(shared.values(), default=-1) + 1)
    for w in pinned:
        data[remap[w]] = words[w]
    lay.remap = remap
    lay.words = len(data)
    out = [_REF.sub(lambda m: f"@D+{remap[int(m.group(1))]}", line) for line in lines]
    return out, data
