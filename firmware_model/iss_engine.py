"""The ISR's tapes run as C3x machine code on the instruction-set simulator (the 'iss' engine).

Each tape the compiled ISR runs -- the settling and the settled sample ISR, the window ends
(firmware_model.isr_tapes) -- is generated as a C3x program (firmware_model.asmgen), assembled
and loaded on a :class:`firmware_model.iss.Machine` of the card's memory map (code in the
external SRAM; the settled ISR's data in RAM0 and RAM1 when it fits, as `rotorfdi firmware
build` places it: one program can have them; the others' data after their code), and run once per
sample (per window end) and stream: the firmware's words in, the program run from its start to
IDLE, the words out.  :class:`IssTape` stands where the compiled ISR calls ``tape.run``; what it
returns has the interpreter's outputs, state and paths, bit for bit, plus each run's cycles as
the ISS counts them (docs/iss.md "Cycles"), which the compiled ISR sets beside the modelled
schedule's (docs/firmware.md "The ISS beside the model").

Events: the chip has no overflow counter; a run that latched ST.LV or ST.LUF counts one
overflow or underflow event (the interpreter counts every operation that saturated or flushed:
equal while no run has more than one).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from firmware_model.asmgen import IssKernel
from firmware_model.asmgen.runner import EXTERNAL

__all__ = ["IssRun", "IssTape"]


class IssRun:
    """One :meth:`IssTape.run`: ``outputs``, ``state``, ``leaf`` as RunResult's, ``events``,
    and ``cycles`` (K, *batch): each run's ISS cycles."""

    def __init__(self, outputs, state, leaf, events: Counter, cycles: np.ndarray):
        self.outputs, self.state, self.leaf = outputs, state, leaf
        self.events, self.cycles = events, cycles


class IssTape:
    """A CompiledKernel (traced for c3x) as a program on the ISS, run as ``CompiledKernel.run``.

    ``regions``: the card's memory map (firmware_model.memmap), whose wait states the ISS
    charges; the code sits in the external SRAM, the data on chip (RAM0 and RAM1) with
    ``onchip`` when it fits there, else after the code (firmware_model.asmgen.runner).
    """

    def __init__(self, tape, regions, *, onchip: bool = False) -> None:
        self.tape = tape
        self.state_spec, self.input_spec = tape.state_spec, tape.input_spec
        self.section_counts = tape.section_counts
        self.iss = IssKernel(tape, None if onchip else EXTERNAL, regions=regions)
        self.runs = 0

    def run(self, inputs: dict, state: dict | None = None, *, engine: str = "iss") -> IssRun:
        """The tape over ``inputs`` {name: (K, *batch)} from ``state``; ``engine`` is ignored
        (the signature is the interpreter's)."""
        first = np.asarray(inputs[next(iter(self.input_spec))])
        k_len, batch = first.shape[0], first.shape[1:]
        done, latched = len(self.iss.cycles), Counter(self.iss.latched)
        outputs, final, leaf = self.iss.run({k: inputs[k] for k in self.input_spec}, state)
        b = int(np.prod(batch, dtype=np.int64))
        cycles = np.array(self.iss.cycles[done:], np.int64).reshape(b, k_len).T
        self.runs += k_len * b
        return IssRun(outputs, final, leaf, self.iss.latched - latched,
                      cycles.reshape((k_len,) + batch))

    def section_cycles(self) -> Counter:
        """{section: ISS cycles of its code} over every run so far."""
        return self.iss.section_cycles()

    @property
    def words(self) -> tuple[int, int]:
        """(code words, data words) of the program."""
        return self.iss.asm.code_words, self.iss.asm.data_words
