"""Where each value slot is while the rows run: in a register of R0-R7 (its 40 bits), in its
two words (hi, lo), or readable from a single-precision word (a constant whose image has 8 zero
LSBs: its hi word; a LOAD's result: the word it loaded).  A local greedy allocation over the
flat tape in its order: a register goes to a free one, else to the one whose value is used
furthest ahead; an evicted value is stored only while still live and not in memory.

Liveness is by the paths: a slot is live at row k while a row that can run at k or after it
reads it — the rows from k to its path's END and, for each GUARD among them, the rows from its
target on (``reach``: spans of rows; an END reads its path's outputs and state).  A GUARD's
target starts with the registers as they are at the GUARD (the generator's snapshot): the
branch keeps them.
"""

from __future__ import annotations

import bisect

__all__ = ["Registers", "REGISTERS"]

REGISTERS = tuple(f"R{j}" for j in range(8))
NEVER = 1 << 60


class Registers:
    """The register file's contents at the row being generated, and the code that moves
    values.  ``uses[s]``: sorted rows reading value slot ``s``; ``shorts``: {slot: word} of the
    values a direct operand reads exactly."""

    def __init__(self, lay, uses: dict, shorts: dict, reach, registers=REGISTERS):
        self.lay, self.uses, self.reach = lay, uses, reach
        self.registers = tuple(registers)     # the ones the program may use
        self.held: dict[str, int | None] = dict.fromkeys(self.registers)   # register -> slot
        self.reg: dict[int, str] = {}                                 # slot -> register
        self.stale: set[int] = set()          # slots whose words do not hold their value
        self.words = dict(shorts)             # slot -> a word LDF reads it from exactly
        self.pinned: set[str] = set()

    # ---- liveness ---------------------------------------------------------------------------
    def _first(self, spans, s: int) -> int:
        u, best = self.uses.get(s, ()), NEVER
        for lo, hi in spans:
            j = bisect.bisect_left(u, lo)
            if j < len(u) and u[j] <= hi:
                best = min(best, u[j])
        return best

    def next_use(self, k: int, s: int) -> int:
        """The first row at ``k`` or after, on a path from ``k``, that reads ``s``."""
        return self._first(self.reach(k), s)

    def dies(self, k: int, s: int) -> bool:
        """No row that can run after ``k`` reads ``s``."""
        return self._first(self.reach(k, after=True), s) == NEVER

    # ---- state ------------------------------------------------------------------------------
    def snapshot(self):
        return dict(self.held), dict(self.reg), set(self.stale), dict(self.words)

    def restore(self, snap) -> None:
        held, reg, stale, words = snap
        self.held, self.reg, self.stale, self.words = dict(held), dict(reg), set(stale), \
            dict(words)

    def where(self, s: int) -> str | None:
        """The register holding ``s`` (pinned for this row), or None."""
        r = self.reg.get(s)
        if r is not None:
            self.pinned.add(r)
        return r

    def short(self, s: int) -> int | None:
        """The word a direct operand reads ``s`` from, or None."""
        return self.words.get(s)

    def hi_word(self, s: int) -> int:
        """A word whose 8 MSBs are ``s``'s exponent (``s`` not in a register)."""
        return self.lay.hi(s) if s not in self.stale else self.words[s]

    def _unbind(self, s: int) -> None:
        r = self.reg.pop(s, None)
        if r is not None:
            self.held[r] = None

    def end_row(self, k: int) -> None:
        self.release_dead(k)
        self.pinned.clear()

    def release_dead(self, k: int) -> None:
        """Registers of values no row after ``k`` reads are free (their last reader, this
        row, may still read them in the instruction that writes the result)."""
        for s in [s for s in self.reg if self.dies(k, s)]:
            self.pinned.discard(self.reg[s])
            self._unbind(s)

    # ---- allocation -------------------------------------------------------------------------
    def _store(self, s: int, r: str) -> list[str]:
        self.stale.discard(s)
        return [f"STF {r}, @D+{self.lay.hi(s)}", f"STI {r}, @D+{self.lay.lo(s)}"]

    def _needs_store(self, k: int, s: int) -> bool:
        return s in self.stale and s not in self.words and self.next_use(k, s) < NEVER

    def _evict(self, k: int, r: str) -> list[str]:
        """``r`` freed: its value stored first while live and in no word."""
        s = self.held[r]
        code = self._store(s, r) if self._needs_store(k, s) else []
        self._unbind(s)
        return code

    def _free(self, k: int, code: list) -> str:
        """A register for this row: a free one, else the furthest-used value's (stored first
        while live and in no word)."""
        free = [r for r in self.registers if self.held[r] is None and r not in self.pinned]
        if free:
            r = free[0]
        else:
            cand = [r for r in self.registers if r not in self.pinned]
            if not cand:
                raise RuntimeError("every register is pinned by one row")
            r = max(cand, key=lambda r: (self.next_use(k, self.held[r]),
                                         not self._needs_store(k, self.held[r])))
            code += self._evict(k, r)
        self.pinned.add(r)
        return r

    def scratch(self, k: int, code: list) -> str:
        """A register for this row's own use (holding no slot afterwards)."""
        return self._free(k, code)

    def acquire(self, k: int, s: int) -> tuple[list[str], str]:
        """(code, register): ``s`` in a register, loaded (LDF of its word, or LDF hi, LDI lo)
        unless already there."""
        r = self.where(s)
        if r is not None:
            return [], r
        w = self.words.get(s)
        if w is None and s in self.stale:
            raise RuntimeError(f"slot {s} is read before any row computes it")
        code = []
        r = self._free(k, code)
        if w is not None:
            code.append(f"LDF @D+{w}, {r}")
        else:
            code += [f"LDF @D+{self.lay.hi(s)}, {r}", f"LDI @D+{self.lay.lo(s)}, {r}"]
        self.held[r], self.reg[s] = s, r
        return code, r

    def source(self, k: int, s: int) -> tuple[list[str], str]:
        """(code, operand) for a 2-operand form: its register, its word, or loaded."""
        r = self.where(s)
        if r is not None:
            return [], r
        w = self.words.get(s)
        if w is not None:
            return [], f"@D+{w}"
        return self.acquire(k, s)

    def result(self, k: int, s: int, code: list, r: str | None = None) -> str:
        """A register for the new value of ``s`` (``r`` if given), its words now stale."""
        code += self.before_write(k, s)
        self._unbind(s)
        if r is None:
            r = self._free(k, code)
        elif self.held[r] is not None:
            self._unbind(self.held[r])
        self.held[r], self.reg[s] = s, r
        self.pinned.add(r)
        self.stale.add(s)
        self.words.pop(s, None)
        return r

    def alias(self, s: int, word: int) -> None:
        """``s`` is LDF of ``word`` (a LOAD): read from there."""
        self._unbind(s)
        self.stale.add(s)
        self.words[s] = word

    def before_write(self, k: int, s: int) -> list[str]:
        """Values read from one of ``s``'s words, still live, into registers first."""
        hit = {self.lay.hi(s), self.lay.lo(s)}
        code = []
        for v in [v for v, w in self.words.items() if w in hit and v != s]:
            if self.next_use(k, v) < NEVER and v not in self.reg and v in self.stale:
                code += self.acquire(k, v)[0]
            del self.words[v]
        return code

    def to_memory(self, k: int, s: int) -> list[str]:
        """``s``'s value into its two words (a row reads them)."""
        if s not in self.stale:
            return []
        code = self.before_write(k, s)
        if s not in self.reg:
            code += self.acquire(k, s)[0]
        return code + self._store(s, self.reg[s])

    def in_memory(self, s: int) -> None:
        """A row wrote ``s``'s words."""
        self._unbind(s)
        self.stale.discard(s)
        self.words.pop(s, None)
