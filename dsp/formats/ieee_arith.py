"""IEEE formats behind the Arith interface: float64 (the reference) and ieee32.

float64 is the reference every target is held against: its elementary routines are numpy's
correctly rounded (or faithfully rounded) functions, not the firmware's iterations.

ieee32 models an IEEE-754 single-precision DSP core: every op rounds to nearest-even in float32
(numpy float32 arithmetic is exactly that), memory holds float32, and the elementary routines are
the same Newton-Raphson / polynomial firmware routines the C3x runs (dsp.formats.elementary).  It
counts the same C3x-class mnemonics, so its instruction mix is comparable with the c3x format's.
"""

from __future__ import annotations

import numpy as np

from dsp.formats.base import Arith

__all__ = ["Float64Arith", "Ieee32Arith"]

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


class _IeeeArith(Arith):
    """Shared body of the two IEEE formats; ``dtype`` fixes the precision."""

    dtype = np.float64

    def _v(self, x):
        return self.dtype(x) if np.ndim(x) == 0 else np.asarray(x, dtype=self.dtype)

    def const(self, x):
        """A constant from a table in memory: LDF."""
        self.count("LDF")
        return self._v(x)

    def encode(self, x):
        """float64 -> memory word (host side, not counted)."""
        return self._v(x)

    def decode(self, word):
        """memory word -> float64 (host side, not counted)."""
        return np.float64(word) if np.ndim(word) == 0 else np.asarray(word, dtype=np.float64)

    def load(self, word):
        self.count("LDF")
        return self._v(word)

    def store(self, v):
        self.count("STF")
        return self._v(v)

    def to_float(self, v):
        return self.decode(v)

    def _finite(self, r):
        """Count overflow to inf (IEEE formats do not saturate; the event must be seen)."""
        bad = ~np.isfinite(r)
        n = int(np.count_nonzero(bad))
        if n:
            self.events["overflow"] += n
        return r

    def add(self, a, b):
        self.count("ADDF")
        with np.errstate(over="ignore", invalid="ignore"):
            return self._finite(self._v(a) + self._v(b))

    def sub(self, a, b):
        self.count("SUBF")
        with np.errstate(over="ignore", invalid="ignore"):
            return self._finite(self._v(a) - self._v(b))

    def mul(self, a, b):
        self.count("MPYF")
        with np.errstate(over="ignore", invalid="ignore"):
            return self._finite(self._v(a) * self._v(b))

    def neg(self, a):
        self.count("NEGF")
        return -self._v(a)

    def abs(self, a):
        self.count("ABSF")
        return np.abs(self._v(a))

    def lt(self, a, b):
        self.count("CMPF")
        return self._v(a) < self._v(b)

    def is_zero(self, a):
        """a == 0 (CMPF against 0.0, Z flag)."""
        self.count("CMPF")
        return self._v(a) == 0

    def where(self, cond, a, b):
        """Conditional load (LDFcond): a where cond else b."""
        self.count("LDFcond")
        r = np.where(cond, self._v(a), self._v(b))
        return r if np.ndim(r) else self.dtype(r)

    def fix(self, a):
        """floor(a) as int32, saturating (FIX)."""
        self.count("FIX")
        f = np.floor(np.asarray(a, dtype=np.float64))
        sat = (f > _INT32_MAX) | (f < _INT32_MIN)
        if np.any(sat):
            self.events["overflow"] += int(np.count_nonzero(sat))
        r = np.clip(np.nan_to_num(f), _INT32_MIN, _INT32_MAX).astype(np.int64)
        return r if r.ndim else int(r)

    def float_(self, i):
        self.count("FLOAT")
        return self._v(i)

    def split_exp(self, a):
        """a = m * 2**e with m in [1, 2) for a > 0 (seed hook; PUSHF, POP, ASH, AND, PUSH, POPF)."""
        self.count("PUSHF"); self.count("POP"); self.count("ASH"); self.count("AND")
        self.count("PUSH"); self.count("POPF")
        m, e = np.frexp(self._v(a))
        m2 = self._v(m * 2)
        e2 = np.asarray(e, dtype=np.int64) - 1
        return m2, (e2 if e2.ndim else int(e2))

    def scale2(self, a, n):
        """a * 2**n, n an integer: 2**n built by integer ops into a float word, then MPYF."""
        self.count("ADDI"); self.count("LSH"); self.count("STI"); self.count("LDF")
        with np.errstate(over="ignore"):
            return self.mul(a, self._v(np.ldexp(1.0, np.clip(n, -1074, 1023))))


class Float64Arith(_IeeeArith):
    """float64: the reference arithmetic (elementary functions are numpy's)."""

    name = "float64"
    dtype = np.float64
    huge = float(np.finfo(np.float64).max)

    def recip(self, a):
        self.count("RECIP")
        return self._reference(lambda x: 1.0 / x, a)

    def rsqrt(self, a):
        self.count("RSQRT")
        return self._reference(lambda x: 1.0 / np.sqrt(x), a)

    def sqrt(self, a):
        self.count("SQRT")
        return self._reference(np.sqrt, a)

    def exp(self, a):
        self.count("EXP")
        return self._reference(np.exp, a)

    def sin(self, a):
        self.count("SIN")
        return self._reference(np.sin, a)

    def cos(self, a):
        self.count("COS")
        return self._reference(np.cos, a)

    def log(self, a):
        self.count("LOG")
        return self._reference(np.log, a)

    def asinh(self, a):
        self.count("ASINH")
        return self._reference(np.arcsinh, a)

    def _reference(self, fn, a):
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            return self._finite(self._v(fn(self._v(a))))


class Ieee32Arith(_IeeeArith):
    """IEEE-754 binary32: round to nearest-even after every op, float32 in memory."""

    name = "ieee32"
    dtype = np.float32
    huge = float(np.finfo(np.float32).max)
