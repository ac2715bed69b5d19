"""Where each slot of a tape lives: words of one data section, addressed from its label ``D``.

A value slot (file ``v``) holds a 40-bit register image, kept as two words: ``hi`` (what STF
stores: exponent and the mantissa's 24 high bits) and ``lo`` (what STI stores: the mantissa's 32
bits).  ``LDF hi`` then ``LDI lo`` rebuilds the image exactly (LDI keeps bits 39-32).  A memory
word (a STORE's result, a ``word`` input) is its ``lo``; its ``hi`` is kept as ``lo >> 8`` (the
image a word has as a register value) only where some operation reads it as a register.
An integer slot (file ``i``) is one word.  Then come the per-leaf outputs, the path taken, the
generator's own constants and scratch words.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DataLayout", "M32", "hi_lo", "image", "spec_kind"]

M32 = 0xFFFFFFFF
SAT_POS, SAT_NEG = 0x7F_7FFFFFFF, 0x7F_80000000     # dsp.formats.c3x's saturated images


def spec_kind(k) -> str:
    """The kind of a state or input spec entry: ``'word'``, ``('word', init)`` -> 'word'."""
    return k[0] if isinstance(k, tuple) else k


def hi_lo(r: int) -> tuple[int, int]:
    """The two words of a register image (or of a memory word, read as one)."""
    return (int(r) >> 8) & M32, int(r) & M32


def image(hi: int, lo: int) -> int:
    """The register image of the words ``hi``, ``lo``: exponent from hi, mantissa from lo."""
    return ((int(hi) >> 24) & 0xFF) << 32 | (int(lo) & M32)


class DataLayout:
    """Word offsets from ``D`` of every slot, output, constant and scratch word."""

    def __init__(self, kernel):
        self.nv, self.ni = len(kernel.v0), len(kernel.i0)
        (self.out_v, _), (self.out_i, _) = kernel.output_slots
        at = 2 * self.nv + self.ni
        self.out_at = {}
        for name in self.out_v:
            self.out_at[name], at = at, at + 2
        for name in self.out_i:
            self.out_at[name], at = at, at + 1
        self.leaf_at, self.tmp_at, at = at, at + 1, at + 2
        self.consts = {"satp": SAT_POS, "satn": SAT_NEG}
        self.const_at = {}
        for name in self.consts:
            self.const_at[name], at = at, at + 2          # hi, lo
        self.scratch_at = at                           # state copied through here (n words)
        self.scratch_words = 2 * len(kernel.state_names[0]) + len(kernel.state_names[1])
        self.words = at + self.scratch_words
        self.v0, self.i0 = kernel.v0, kernel.i0
        self.share: dict[int, int] = {}
        """{slot: state slot}: a STORE's result written straight into the state words it
        becomes (generate._coalesce)."""
        self.remap: dict[int, int] | None = None
        """{offset: word in the packed section} once compact.compact has run."""

    def word(self, offset: int) -> int:
        """Where the word at ``offset`` of this layout is in the section as emitted."""
        return offset if self.remap is None else self.remap[offset]

    def hi(self, s: int) -> int:
        return 2 * self.share.get(s, s)

    def lo(self, s: int) -> int:
        return 2 * self.share.get(s, s) + 1

    def i(self, s: int) -> int:
        return 2 * self.nv + s

    def initial_words(self) -> list[int]:
        """The section's words as loaded: the tape's constant pool, the generator's constants,
        zero elsewhere (the runner writes state and inputs)."""
        w = np.zeros(self.words, np.int64)
        for s, r in enumerate(self.v0):
            w[2 * s], w[2 * s + 1] = hi_lo(r)
        for s, x in enumerate(self.i0):
            w[self.i(s)] = int(x) & M32
        for name, r in self.consts.items():
            w[self.const_at[name]], w[self.const_at[name] + 1] = hi_lo(r)
        return [int(x) for x in w]
