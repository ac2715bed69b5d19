"""The TMS320C3x float behind the Arith interface (bit-exact through dsp.formats.c3x).

Register values are 40-bit extended-precision images ``exp8 << 32 | man32`` (Python int, or an
int64 array for a batch of streams); words are 32-bit memory images.  ``store`` is STF (the 8
low mantissa bits are dropped: truncation), ``load`` is LDF.  Every op goes through
dsp.formats.c3x with flags, and V / UF become ``events['overflow']`` / ``events['underflow']``
per element -- the chip saturates and flushes, the run reports how often.
"""

from __future__ import annotations

import numpy as np

from dsp.formats import c3x
from dsp.formats.base import Arith

__all__ = ["C3xArith"]

_V, _N, _UF = 0x02, 0x08, 0x10
_ZERO_EXP = 0x80


class C3xArith(Arith):
    """TMS320C3x single (memory) / extended (register) float; SPRU031 §5."""

    name = "c3x"
    huge = c3x.decode(0x7F7FFFFF)          # most positive single, (2 - 2**-23) 2**127

    def __init__(self) -> None:
        super().__init__()
        self._const_words: dict[float, int] = {}

    # ---- memory -----------------------------------------------------------------------
    def encode(self, x):
        """float64 -> memory word by TI's RND rule (host side: an assembler's job, not counted)."""
        return c3x.encode(x)

    def decode(self, word):
        """memory word -> exact float64 (host side, not counted)."""
        return c3x.decode(word)

    def const(self, x):
        """A constant from a table in memory: the word is assembled once, then LDF."""
        word = self._const_words.get(x)
        if word is None:
            word = self._const_words[x] = c3x.encode(float(x))
        self.count("LDF")
        return c3x.ldf(word)

    def load(self, word):
        self.count("LDF")
        return c3x.ldf(word)

    def store(self, v):
        self.count("STF")
        return c3x.stf(v)

    def to_float(self, v):
        """Exact value of a register image (observation, not counted)."""
        return c3x.decode_reg(v)

    # ---- arithmetic ---------------------------------------------------------------------
    def _flagged(self, mnemonic, fn, *args):
        self.count(mnemonic)
        reg, st = fn(*args, with_flags=True)
        self._note(st)
        return reg

    def _note(self, st):
        self._tally("overflow", np.bitwise_and(st, _V))
        self._tally("underflow", np.bitwise_and(st, _UF))

    def _tally(self, event, mask):
        """events[event] += number of nonzero elements of mask (no key for none)."""
        n = int(np.count_nonzero(mask))
        if n:
            self.events[event] += n

    def add(self, a, b):
        return self._flagged("ADDF", c3x.addf, a, b)

    def sub(self, a, b):
        return self._flagged("SUBF", c3x.subf, a, b)

    def mul(self, a, b):
        return self._flagged("MPYF", c3x.mpyf, a, b)

    def neg(self, a):
        return self._flagged("NEGF", c3x.negf, a)

    def abs(self, a):
        return self._flagged("ABSF", c3x.absf, a)

    def rnd(self, a):
        """RND: nearest single, ties toward +inf, so the next STF loses nothing [TI §5.8]."""
        return self._flagged("RND", c3x.rnd, a)

    def lt(self, a, b):
        """a < b from the N flag of CMPF a - b (saturating, so no wrap-around)."""
        self.count("CMPF")
        return _as_bool(np.bitwise_and(c3x.cmpf(a, b), _N) != 0)

    def is_zero(self, a):
        """a == 0: CMPF against 0.0 sets Z exactly when the exponent is -128."""
        self.count("CMPF")
        return _as_bool(np.bitwise_and(np.right_shift(a, 32), 0xFF) == _ZERO_EXP)

    def where(self, cond, a, b):
        """LDFcond: a where cond else b (a 40-bit register copy)."""
        self.count("LDFcond")
        if isinstance(cond, np.ndarray) or isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return np.where(cond, a, b).astype(np.int64)
        return a if cond else b

    def fix(self, a):
        """floor(a) as int32, saturating (FIX); V counted as overflow."""
        self.count("FIX")
        i, st = c3x.fix(a, with_flags=True)
        self._note(st)
        return i

    def float_(self, i):
        self.count("FLOAT")
        return c3x.float_(i)

    # ---- exponent hooks for dsp.formats.elementary -----------------------------------------------
    def split_exp(self, a):
        """a = m 2**e, m in [1, 2) for a > 0: PUSHF a; POP; ASH -24 (e); AND 0FFFFFFh; PUSH; POPF.

        The PUSHF image is a truncated single, so m carries 24 bits: enough for a seed.
        """
        for op in ("PUSHF", "POP", "ASH", "AND", "PUSH", "POPF"):
            self.count(op)
        word = c3x.stf(a)
        # e: sext(w[31:24]); m: exponent 0
        e = np.right_shift(np.left_shift(np.asarray(word, dtype=np.int64), 32), 56)
        m = c3x.ldf(np.bitwise_and(word, 0x00FFFFFF))
        return m, (e if e.ndim else int(e))

    def scale2(self, a, n):
        """a * 2**n: 2**n assembled as the word n << 24 (range-checked), LDF, MPYF.

        n > 127 saturates (overflow event), n < -127 flushes to 0 (underflow event), as the
        firmware's range check on n does.  Branch-free, so the counts never depend on n.
        """
        for op in ("CMPI", "CMPI", "LSH", "STI", "LDF"):
            self.count(op)
        n = np.asarray(n, dtype=np.int64)
        over, under = n > 127, n < -127
        word = np.where(under, 0x80000000, np.left_shift(np.clip(n, -127, 127) & 0xFF, 24))
        r = self.mul(a, c3x.ldf(word if word.ndim else int(word)))
        nonzero = np.bitwise_and(np.right_shift(a, 32), 0xFF) != _ZERO_EXP
        self._tally("overflow", over & nonzero)
        self._tally("underflow", under & nonzero)
        big = np.where(np.bitwise_and(a, 0x80000000) != 0, c3x.SAT_NEG, c3x.SAT_POS)
        r = np.where(over & nonzero, big, r).astype(np.int64)
        return r if r.ndim else int(r)


def _as_bool(x):
    return x if np.ndim(x) else bool(x)
