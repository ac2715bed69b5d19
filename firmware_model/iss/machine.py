"""The simulator as a Python object: load a program, run it, read registers and memory.

>>> m = Machine()
>>> m.load(assemble(source, {".text": 0x000400}).image())     # {address: word}
>>> result = m.run(10_000)          # RunResult(status, instructions, cycles)
>>> m["R0"], m.float("R0"), m.read(0x87FE00)
>>> m.cycles, m.cycles_in(0x400, 0x4FF)           # totals, and those charged to an address range
>>> m.devices(adc=codes, pulses=pulse_edges(times, f_h1=30e6))   # interrupts and devices
>>> m.run(10**7, until=m.cycles + 300_000)         # stop at a cycle count
>>> m.host_link(), m.interrupts()                 # words written to the host link, ISRs taken
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dsp.formats import c3x

from ..asm.encoding import REGISTERS
from ..memmap import C32_MAP, DEVICE_ADDRESSES
from . import layout as L
from .cache import empty_cache
from .conditions import condition_table
from .core import empty_state, run_table
from .decode import DecodeError, decode_program, decode_word
from .devices import timer_count
from .interrupts import ENTRY_CYCLES, IF_NAMES, PHOTO_SWITCH_INT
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
                 cycles: bool = True, interrupt_entry: int = ENTRY_CYCLES):
        """``regions``: the memory map (``memmap.c32_map``: its wait states time the accesses).
        ``cycles``: run the cycle model (docs/iss.md "Cycles"); without it only instructions
        are counted.  ``loop``: the compiled loop; its pure-Python original
        ``run_table.py_func`` runs the same code with module names looked up at run time (a
        debugger can step it, and a test can plant a fault in it).  ``interrupt_entry``: the
        cycles of an interrupt's entry (interrupts.ENTRY_CYCLES: a TRAP's 5 + 2)."""
        self.loop = loop
        self.timed = cycles
        self.memory = Memory(regions, sram_words)
        self.page_costs = page_costs(self.memory.regions)
        self.cache = empty_cache()
        self.regs, self.ctl = empty_state()
        self.ctl[L.K_ENTRY] = interrupt_entry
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
        self.ctl[L.K_IDLING] = 0

    def reset(self) -> None:
        """The reset interrupt: ST, IE, IF, IOF cleared, PC loaded from the reset vector at
        address 0 [SPRU031 §7.6; the C32's table base ITTP is 0 after reset]; the other
        registers, memory, the counts and the devices' inputs are kept."""
        for name in ("ST", "IE", "IF", "IOF"):
            self[name] = 0
        self.pc = self.read(0) & 0xFFFFFF

    def timer_count(self, timer: int) -> int:
        """Timer 0's or 1's counter now (at the cycle count), as a read would see it."""
        if timer not in (0, 1):
            raise ValueError(f"timer must be 0 or 1, got {timer!r}")
        return int(timer_count(self.ctl, L.K_TIMER + timer * L.TIMER_SLOTS, self.cycles))

    def devices(self, *, adc=None, pulses=None, host_words: int = 1 << 16,
                photo_int: int = PHOTO_SWITCH_INT) -> None:
        """Give the devices their inputs (docs/iss.md "Interrupts and devices").

        ``adc``: codes, shape (samples, 2): what successive reads of ``adc_y1`` and
        ``adc_y2`` return.  ``pulses``: photo-switch edges in cycles from the start of timer 1
        (``interrupts.pulse_edges``), increasing; each sets IF bit ``photo_int`` (INT0..3).
        ``host_words``: words the host link keeps (later ones are dropped, and counted).
        The counts so far (codes read, edges seen, words written) start again.
        """
        codes = np.zeros((0, 2), dtype=np.int64) if adc is None else np.asarray(adc)
        if codes.ndim != 2 or codes.shape[1] != 2:
            raise ValueError(f"ADC codes must have shape (samples, 2), got {codes.shape}")
        edges = np.zeros(0, dtype=np.int64) if pulses is None else np.asarray(pulses)
        if edges.ndim != 1 or np.any(edges < 0) or np.any(np.diff(edges) < 0):
            raise ValueError("pulse edges must be a 1-D increasing array of cycles >= 0")
        if photo_int not in range(4):
            raise ValueError(f"photo_int must be 0..3 (INT0..INT3), got {photo_int!r}")
        if isinstance(host_words, bool) or not isinstance(host_words, int) or host_words < 0:
            raise ValueError(f"host_words must be an integer >= 0, got {host_words!r}")
        head = self.ctl[:L.NCTL].copy()
        head[[L.K_PULSE_BIT, L.K_PULSE_NEXT, L.K_PULSE_N, L.K_PULSE_AT]] = (
            photo_int, 0, len(edges), L.NCTL)
        head[[L.K_ADC_N, L.K_ADC_NEXT0, L.K_ADC_NEXT1, L.K_ADC_AT]] = (
            len(codes), 0, 0, L.NCTL + len(edges))
        head[[L.K_HOST_CAP, L.K_HOST_N, L.K_HOST_DROPPED, L.K_HOST_AT]] = (
            host_words, 0, 0, L.NCTL + len(edges) + codes.size)
        self.ctl = np.concatenate([head, edges.astype(np.int64),
                                   codes.T.reshape(-1).astype(np.int64),
                                   np.zeros(host_words, dtype=np.int64)])

    def host_link(self) -> np.ndarray:
        """The words written to the host-link port so far (as 32-bit words)."""
        at = int(self.ctl[L.K_HOST_AT])
        return self.ctl[at:at + int(self.ctl[L.K_HOST_N])].copy()

    @property
    def host_dropped(self) -> int:
        """Host-link words dropped because the buffer was full."""
        return int(self.ctl[L.K_HOST_DROPPED])

    def interrupts(self) -> dict[str, int]:
        """{IF bit name: interrupts taken} for every source taken at least once."""
        taken = self.ctl[L.K_TAKEN:L.K_TAKEN + L.IF_BITS]
        return {IF_NAMES[i]: int(n) for i, n in enumerate(taken) if n}

    @property
    def missed_events(self) -> int:
        """Events (TINT, photo-switch edges) that found their IF bit still set: lost."""
        return int(self.ctl[L.K_MISSED])

    @property
    def idle_cycles(self) -> int:
        """Cycles spent waiting in IDLE (in ``cycles``, charged to no word)."""
        return int(self.ctl[L.K_IDLE_CYCLES])

    @property
    def interrupt_entry(self) -> int:
        """Cycles of one interrupt entry (in ``cycles``, charged to no word): an ISR's cost
        is ``cycles_in`` its range + its ``interrupts()`` count times this."""
        return int(self.ctl[L.K_ENTRY])

    def run(self, max_instructions: int, *, until: int | None = None) -> RunResult:
        """Execute until IDLE with nothing left to wake it, a branch to itself,
        ``max_instructions`` words, or (``until``) the cycle count reaching that cycle at an
        event check (status ``cycle limit``; a run stopped inside IDLE's wait waits on)."""
        before = self.cycles
        self.ctl[L.K_LIMIT] = L.NEVER if until is None else until
        self.ctl[L.K_NEXT] = 0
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
            if address in (DEVICE_ADDRESSES["adc_y1"], DEVICE_ADDRESSES["adc_y2"]):
                raise SimulationError(f"0x{self.pc:06X}: ADC read at 0x{address:06X} past the "
                                      f"last of its {int(self.ctl[L.K_ADC_N])} codes")
            raise SimulationError(f"0x{self.pc:06X}: access to 0x{address:06X}, which the "
                                  f"simulator does not back")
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
        return int(self.profile_rows[self.profile_index([(start, end)])].sum())

    def profile_index(self, ranges) -> np.ndarray:
        """The rows of ``profile_rows`` that count the loaded words in ``ranges`` [(start,
        end)] (inclusive): ``profile_rows[index].sum()`` is their cycles so far, cheap enough
        to read after every period of a run."""
        out = []
        for start, end in ranges:
            addr = np.arange(start, end + 1)
            page = self.code_pages[addr >> L.PAGE_BITS]
            keep = page >= 0
            out.append(page[keep] * L.PAGE + (addr[keep] & (L.PAGE - 1)))
        return np.concatenate(out) if out else np.zeros(0, np.int64)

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
