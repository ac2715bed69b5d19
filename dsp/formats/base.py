"""The one number-format interface every dsp kernel is written over.

A kernel never touches numbers directly: it calls ``ar.add(a, b)``, ``ar.mul(a, b)``,
``ar.store(v)`` ... on an :class:`Arith` object, so the same source runs as the float64 reference
(``Float64Arith``), as IEEE single (``Ieee32Arith``), bit-exact TMS320C3x (``C3xArith``) or fixed
point (``FixedArith``).  docs/design.md, "Number formats: one contract".

Values
    A *register value* is what an arithmetic op takes and returns: a float (float64 / ieee32),
    a 40-bit C3x extended-register image, or a raw fixed-point integer.  A *word* is what
    ``store`` returns and ``load`` takes: a 32-bit memory word (c3x), a raw integer (fixed) or the
    float itself.  Scalars and numpy arrays are both accepted; an array is a batch of
    independent streams and every op works elementwise on it.

Counting
    Every primitive increments ``counts[MNEMONIC]`` once per call, whatever the batch size, so
    ``counts`` is the instruction mix of ONE stream.  firmware_model turns it into cycles; no
    file in dsp/ holds a cycle number.  Overflow, underflow and saturation are counted per element
    in ``events`` -- never silent.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from dsp.formats import elementary

__all__ = ["Arith"]

class Arith:
    """Base of the number formats: counting plus the elementary routines.

    Subclasses implement the primitives (``const``, ``load``, ``store``, ``to_float``, ``add``,
    ``sub``, ``mul``, ``neg``, ``abs``, ``lt``, ``fix``, ``float_``, ``where``) and the two
    exponent hooks the elementary routines need (``split_exp``, ``scale2``).
    """

    name = "abstract"

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.events: Counter[str] = Counter()

    # ---- bookkeeping -----------------------------------------------------------------
    def count(self, mnemonic: str, n: int = 1) -> None:
        """Charge ``n`` executions of ``mnemonic`` (per stream)."""
        self.counts[mnemonic] += n

    def reset_counts(self) -> None:
        """Forget the instruction counts (events are kept: they are a run's health record)."""
        self.counts.clear()

    # ---- compound primitives written once ----------------------------------------------
    def mac(self, acc, a, b):
        """acc + a*b: MPYF then ADDF (on the C3x the pair issues as MPYF3||ADDF3)."""
        return self.add(acc, self.mul(a, b))

    def rnd(self, a):
        """Round a register to the memory word's precision before a store (c3x RND).

        The identity where registers already hold memory precision (float64, ieee32, fixed).
        """
        return a

    def gt(self, a, b):
        """a > b, by the same CMPF as ``lt`` with the operands swapped."""
        return self.lt(b, a)

    # ---- integer ALU (exponent arithmetic of the elementary routines) -------------------
    def iand(self, i, mask: int):
        """i & mask (AND #mask); a nonzero result is a true condition for ``where``."""
        self.count("AND")
        return _int(np.bitwise_and(i, mask))

    def isub(self, i, j):
        """i - j (SUBI)."""
        self.count("SUBI")
        return _int(np.subtract(i, j))

    def ineg(self, i):
        """-i (NEGI)."""
        self.count("NEGI")
        return _int(np.negative(i))

    def ash(self, i, n: int):
        """Arithmetic shift of i by the constant n (ASH #n): left for n > 0, right for n < 0."""
        self.count("ASH")
        return _int(np.left_shift(i, n) if n >= 0 else np.right_shift(i, -n))

    # ---- elementary routines (the C3x has no divide or sqrt instruction) ----------------
    def recip(self, a):
        """1/a by Newton-Raphson from an exponent seed (dsp.formats.elementary.recip)."""
        return elementary.recip(self, a)

    def div(self, a, b):
        """a/b as a * (1/b)."""
        return self.mul(a, self.recip(b))

    def rsqrt(self, a):
        """1/sqrt(a) by Newton-Raphson (dsp.formats.elementary.rsqrt)."""
        return elementary.rsqrt(self, a)

    def sqrt(self, a):
        """sqrt(a) = a * rsqrt(a); sqrt(0) = 0."""
        return elementary.sqrt(self, a)

    def exp(self, a):
        """e**a by 2**n * p(f) (dsp.formats.elementary.exp)."""
        return elementary.exp(self, a)

    def log(self, a):
        """ln(a) from the exponent and a polynomial in the mantissa (dsp.formats.elementary.log)."""
        return elementary.log(self, a)

    def asinh(self, a):
        """asinh(a) = sign(a) ln(|a| + sqrt(a^2 + 1)) (dsp.formats.elementary.asinh)."""
        return elementary.asinh(self, a)

    def sin(self, a):
        """sin(a) by turn reduction and an odd polynomial (dsp.formats.elementary.sin)."""
        return elementary.sin(self, a)

    def cos(self, a):
        """cos(a) = sin of the quarter-turn-shifted reduced angle (dsp.formats.elementary.cos)."""
        return elementary.cos(self, a)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"


def _int(x):
    """A numpy integer result as a Python int when scalar (as the formats return FIX)."""
    return x if np.ndim(x) else int(x)
