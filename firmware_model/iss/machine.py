"""The simulator as a Python object: load a program, run it, read registers and memory.

>>> m = Machine()
>>> m.load(assemble(source, {".text": 0x000400}).image())     # {address: word}
>>> result = m.run(10_000)          # RunResult(status, instructions, cycles)
>>> m["R0"], m.float("R0"), m.read(0x87FE00)
>>> m.cycles, m.cycles_in(0x400, 0x4FF)           # totals, and those charged to an address range
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dsp.formats import c3x

from ..asm.encoding import REGISTERS
from ..memmap import C32_MAP
from . import layout as L
from .cache import empty_cache
from .conditions import condition_table
from .core import empty_state, run_table
from .decode import DecodeError, decode_program, decode_word
from .memory import Memory
from .pipeline import page_costs

__all__ = ["Machine", "RunResult", "SimulationError"]


class SimulationError(RuntimeError):
    """The run stopped on a word it cannot execute or a memory access it cannot serve."""


class RunResult(NamedTuple):
    """Why a run stopped (``status``: one of layout.STATUS_NAMES), the words it executed and
    the cycles they took.

    ``instructions`` counts executed words (a repeated one each time); ``cycles`` is the cycle
    model's count (docs/iss.md "Cycles"), 0 for a machine built with ``cycles=False``.
    """

    status: str
    instructions: int
    cycles: int = 0


class Machine:
    """A TMS320C32 at the instruction level (docs/iss.md): registers, memory, decoded code."""

    def __init__(self, regions=C32_MAP, sram_words: int = 0x10000, *, loop=run_table,
                 cycles: bool = True):
        """``regions``: the memory map (``memmap.c32_map``: its wait states time the accesses).
        ``cycles``: run the cycle model (docs/iss.md "Cycles"); without it only instructions
        are counted.  ``loop``: the compiled loop; its pure-Python original
        ``run_table.py_func`` runs the same code with module names looked up at run time (a
        debugger can step it, and a test can plant a fault in it)."""
        self.loop = loop
        self.timed = cycles
        self.memory = Memory(regions, sram_words)
        self.page_costs = page_costs(self.memory.regions)
        self.cache = empty_cache()
        self.regs, self.ctl = empty_state()
        self.table, self.code_pages = decode_program({})
        self.profile_rows = np.zeros(len(self.table), dtype=np.int64)
        self.image: dict[int, int] = {}
        self.conditions = condition_table()
        self.instructions = 0

    def load(self, image: dict[int, int], entry: int | None = None) -> None:
        """Put ``image`` {address: word} in memory, decode it, and set PC (default: lowest)."""
        self.memory.back(image)
        for a, w in image.items():
            self.memory.write(a, w)
        self.image = {**self.image, **{a: w & 0xFFFFFFFF for a, w in image.items()}}
        old_rows, old_pages = self.profile_rows, self.code_pages
        self.table, self.code_pages = decode_program(self.image)
        self.profile_rows = np.zeros(len(self.table), dtype=np.int64)
        for page in np.flatnonzero(old_pages >= 0):       # keep the cycles charged so far
            new, old = self.code_pages[page] * L.PAGE, old_pages[page] * L.PAGE
            self.profile_rows[new:new + L.PAGE] = old_rows[old:old + L.PAGE]
        self.pc = min(image) if entry is None else entry

    @property
    def pc(self) -> int:
        return int(self.ctl[L.K_PC])

    @pc.setter
    def pc(self, address: int) -> None:
        self.ctl[L.K_PC] = address & 0xFFFFFF
        self.ctl[L.K_DELAY] = 0
        self.ctl[L.K_NOFETCH] = 0

    def run(self, max_instructions: int) -> RunResult:
        """Execute until IDLE, a branch to itself, or ``max_instructions`` words."""
        before = self.cycles
        status, n = self.loop(self.table, self.code_pages, self.regs, self.memory.data,
                              self.memory.pages, self.ctl, self.conditions, max_instructions,
                              self.timed, self.page_costs, self.cache, self.profile_rows)
        self.instructions += n
        if status == L.RUN_INVALID:
            pc = self.pc
            try:
                decode_word(self.image[pc], pc)
            except DecodeError as e:
                raise SimulationError(str(e)) from None
        if status == L.RUN_NOCODE:
            raise SimulationError(f"0x{self.pc:06X}: no program word loaded there")
        if status == L.RUN_FAULT:
            address = int(self.ctl[L.K_FAULT])
            self.ctl[L.K_FAULT] = -1
            raise SimulationError(f"0x{self.pc:06X}: access to 0x{address:06X}, which the "
                                  f"simulator does not back (no device model yet)")
        return RunResult(L.STATUS_NAMES[status], int(n), self.cycles - before)

    @property
    def cycles(self) -> int:
        """Cycles of every run so far (the cycle model's count)."""
        return int(self.ctl[L.K_CYCLES])

    def profile(self) -> dict[int, int]:
        """{address: cycles charged to the word there} for every word that took cycles."""
        out = {}
        for page in np.flatnonzero(self.code_pages >= 0):
            rows = self.profile_rows[self.code_pages[page] * L.PAGE:][:L.PAGE]
            for i in np.flatnonzero(rows):
                out[int(page) * L.PAGE + int(i)] = int(rows[i])
        return out

    def cycles_in(self, start: int, end: int) -> int:
        """Cycles charged to the words at ``start``..``end`` (inclusive): a routine's cost,
        stalls and wait states included, when its code occupies that range."""
        return sum(c for a, c in self.profile().items() if start <= a <= end)

    def __getitem__(self, name: str) -> int:
        """Register by name: R0-R7 as 40-bit images, the others as 32-bit words."""
        return int(self.regs[REGISTERS[name.upper()]])

    def __setitem__(self, name: str, value: int) -> None:
        num = REGISTERS[name.upper()]
        self.regs[num] = value & (0xFF_FFFFFFFF if num < 8 else 0xFFFFFFFF)

    def float(self, name: str) -> float:
        """R0-R7 as a value (``dsp.formats.c3x.decode_reg``)."""
        return float(c3x.decode_reg(self[name]))

    def read(self, address: int) -> int:
        """The memory word at ``address``."""
        return self.memory.read(address)

    def write(self, address: int, word: int) -> None:
        """Store a word (code already decoded is not re-decoded: load() does that)."""
        self.memory.write(address, word)
