"""Run a generated kernel on the instruction-set simulator, sample by sample (the tests' oracle
side: inputs and state written to their slots, the program run to IDLE, outputs read back).

Results come back as the interpreter's :meth:`CompiledKernel.run` gives them (outputs
``(K, batch)``, final state, the path each step took) for one stream, or a batch of streams
run one after another.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..asm import assemble
from ..iss import Machine
from ..iss.layout import ST_LUF, ST_LV
from .generate import generate
from .layout import M32, hi_lo, image, spec_kind

__all__ = ["IssKernel", "TEXT", "ONCHIP", "EXTERNAL"]

TEXT = 0x000100          # code at the bottom of the external SRAM
ONCHIP = 0x87FE00        # RAM0 (RAM1 follows): 512 words
EXTERNAL = "external"    # data after the code, page aligned


def _signed(w: int) -> int:
    w &= M32
    return w - (1 << 32) if w >> 31 else w


class IssKernel:
    """A generated kernel assembled and loaded: :meth:`run` as ``CompiledKernel.run``.

    ``data``: the data section's base, or :data:`EXTERNAL` (right after the code in the
    external SRAM); by default :data:`ONCHIP` when it fits in the 512 words of RAM0 and RAM1,
    else external.
    """

    def __init__(self, kernel, data: int | None = None, budget: int = 1_000_000, *,
                 regions=None):
        self.kernel, self.asm = kernel, generate(kernel)
        lay = self.asm.layout
        if data is None:
            data = ONCHIP if lay.words <= 512 else EXTERNAL
        if data == EXTERNAL:
            data = (TEXT + self.asm.code_words + 0xFF) & ~0xFF
        if (data >> 16) != ((data + lay.words - 1) >> 16):
            raise ValueError("the data section crosses a 64K-word page (DP holds one)")
        self.base, self.budget = data, budget
        self.program = assemble(self.asm.source, {".text": TEXT, ".data": data})
        self.machine = Machine() if regions is None else Machine(regions)
        self.machine.load(self.program.image(), entry=TEXT)
        self.instructions: list[int] = []
        self.cycles: list[int] = []         # the cycle model's count of each run (docs/iss.md)
        self.latched = Counter()            # runs that latched ST.LV / ST.LUF (docs/asmgen.md)
        starts = [self.program.symbols[label] for label, _ in self.asm.sections]
        ends = starts[1:] + [TEXT + self.asm.code_words]
        self.section_ranges = [(name, a, b - 1) for (_, name), a, b in
                               zip(self.asm.sections, starts, ends)]
        """[(section, first address, last address)] of the code, in address order."""

    def section_cycles(self) -> Counter:
        """{section: cycles} charged to each kernel's code over every run so far."""
        out = Counter()
        for name, a, b in self.section_ranges:
            out[name] += self.machine.cycles_in(a, b)
        return out

    # ---- slots -----------------------------------------------------------------------------
    def _wv(self, s: int, r: int) -> None:
        hi, lo = hi_lo(r)
        lay = self.asm.layout
        self.machine.write(self.base + lay.word(lay.hi(s)), hi)
        self.machine.write(self.base + lay.word(lay.lo(s)), lo)

    def _rv(self, offset: int, word_only: bool = False) -> int:
        """The value whose hi word is at layout ``offset`` (its lo follows)."""
        lay = self.asm.layout
        lo = self.machine.read(self.base + lay.word(offset + 1))
        return lo if word_only else image(self.machine.read(self.base + lay.word(offset)), lo)

    def _wi(self, s: int, x: int) -> None:
        lay = self.asm.layout
        self.machine.write(self.base + lay.word(lay.i(s)), int(x) & M32)

    def _ri(self, offset: int) -> int:
        return _signed(self.machine.read(self.base + self.asm.layout.word(offset)))

    def step(self) -> int:
        """One run of the program from ``start`` to IDLE; the path (leaf) it took."""
        self.machine.pc = TEXT
        res = self.machine.run(self.budget)
        if res.status != "idle":
            raise RuntimeError(f"the generated kernel stopped with {res.status}")
        st = self.machine["ST"]
        for mask, event in ((ST_LV, "overflow"), (ST_LUF, "underflow")):
            if st & mask:
                self.latched[event] += 1
        self.machine["ST"] = st & ~(ST_LV | ST_LUF)
        self.instructions.append(res.instructions)
        self.cycles.append(res.cycles)
        return self._ri(self.asm.layout.leaf_at)

    def run(self, inputs: dict, state: dict | None = None):
        """(outputs {name: (K,) or (K, batch)}, state {name: final}, leaf (K, ...)) as the tape
        interpreter's RunResult holds them; a batch's streams run one after another."""
        ker = self.kernel
        first = np.asarray(inputs[next(iter(ker.input_spec))])
        k_len, batch = first.shape[0], first.shape[1:]
        b = int(np.prod(batch, dtype=np.int64))
        flat = {n: np.asarray(v).reshape(k_len, b) for n, v in inputs.items()}
        init = {n: state[n] if state and n in state else w
                for n, (_, w) in ker.state_spec.items()}
        init = {n: np.broadcast_to(np.asarray(w), batch).reshape(b) for n, w in init.items()}
        lay = self.asm.layout
        (ov, _), (oi, _) = ker.output_slots
        outs = {n: np.zeros((k_len, b), np.int64) for n in (*ov, *oi)}
        final = {n: np.zeros(b, np.int64) for n in ker.state_spec}
        leaf = np.zeros((k_len, b), np.int64)
        sv, si = (dict(zip(names, (int(x) for x in slots)))
                  for names, slots in zip(ker.state_names, ker.state_slots))
        iv, ii = (dict(zip(names, (int(x) for x in slots)))
                  for names, slots in zip(ker.input_names, ker.input_slots))
        words = {n for n, k in ker.state_spec.items() if spec_kind(k) == "word"}
        for j in range(b):
            for n, s in sv.items():
                self._wv(s, init[n][j])
            for n, s in si.items():
                self._wi(s, init[n][j])
            for k in range(k_len):
                for n, s in iv.items():
                    self._wv(s, flat[n][k, j])
                for n, s in ii.items():
                    self._wi(s, flat[n][k, j])
                leaf[k, j] = self.step()
                for n in ov:
                    outs[n][k, j] = self._rv(lay.out_at[n])
                for n in oi:
                    outs[n][k, j] = self._ri(lay.out_at[n])
            for n, s in sv.items():
                final[n][j] = self._rv(lay.hi(s), word_only=n in words)
            for n, s in si.items():
                final[n][j] = self._ri(lay.i(s))
        outputs = {n: (a.astype(bool) if ker.output_kinds[n] == "bool" else a)
                   .reshape((k_len,) + batch) for n, a in outs.items()}
        final = {n: a.reshape(batch) if batch else int(a[0]) for n, a in final.items()}
        return outputs, final, leaf.reshape((k_len,) + batch)
