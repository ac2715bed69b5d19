"""Fixed point behind the Arith interface (integer-exact through dsp.formats.fixed).

One Q format per Arith object, the *working format*, holds every register value; products are
exact in the double-width format and requantized to it with the object's rounding and overflow
rule.  Every primitive charges the C3x integer instructions dsp.formats.fixed_ops counts for it
(MPYI is 24 x 24 bits: a product of wider words costs the 16-bit limb decomposition), and every
overflow is counted in ``events['overflow']``.

Per-variable formats: ``formats`` maps a variable name (firmware_model.per_variable' names,
``array.word``) to the Q format its memory word has, or to a
:class:`dsp.formats.fixed.Normalised` word (a mantissa with its own exponent: the value keeps that
many significant bits).  A store given that name requantizes the register from the working
format into the variable's format (a shift with the object's rounding, saturated) and the word
is read back aligned to the working format; both shifts are charged as the integer instructions
they are (dsp.formats.fixed_ops.quantize_ops) and a saturation counts in
``var_overflows[name]`` as well as in ``events['overflow']``.  A name without a format is kept
in the working format.  docs/arithmetic-fixed.md, "Per-variable formats".
"""

from __future__ import annotations

from collections import Counter
from typing import Mapping

import numpy as np

from dsp.formats import elementary, fixed, fixed_ops
from dsp.formats.base import Arith
from dsp.formats.fixed import Normalised, Overflow, QFormat, Rounding

__all__ = ["FixedArith"]


class FixedArith(Arith):
    """Signed fixed point in one Q format, e.g. ``FixedArith(QFormat.parse('q8.24'))``."""

    def __init__(self, q: QFormat, *, rounding: Rounding = Rounding.HALF_UP,
                 overflow: Overflow = Overflow.SATURATE,
                 formats: Mapping[str, QFormat] | None = None) -> None:
        super().__init__()
        self.q, self.rounding, self.overflow = q, rounding, overflow
        self.formats = dict(formats or {})
        self.var_overflows: Counter[str] = Counter()
        self.name = str(q).lower()
        self.status = fixed.FixedStatus()
        # the largest value a double holds exactly: max_raw itself rounds up past the range
        # beyond 53 bits, and const(huge) would count an overflow on every call
        drop = max(0, q.word - 1 - 53)
        self.huge = fixed.to_float(q.max_raw >> drop << drop, q)
        pw, pf = fixed.product_format(q, q)
        self._words = -(-q.word // 32)
        self._ops = {
            "add": fixed_ops.add_ops(q, overflow), "sub": fixed_ops.sub_ops(q, overflow),
            "neg": fixed_ops.neg_ops(q, overflow), "cmp": fixed_ops.compare_ops(q),
            "mul": dict(Counter(fixed_ops.mpy_ops(q, q))
                        + Counter(fixed_ops.quantize_ops(pw, pf, q, rounding, overflow))),
        }

    # ---- bookkeeping -----------------------------------------------------------------
    def _charge(self, kind: str) -> None:
        for mnemonic, n in self._ops[kind].items():
            self.count(mnemonic, n)

    def _sync(self, before: int) -> None:
        if self.status.overflows != before:
            self.events["overflow"] += self.status.overflows - before

    def _op(self, kind, fn, *args):
        self._charge(kind)
        before = self.status.overflows
        r = fn(*args, status=self.status)
        self._sync(before)
        return r

    # ---- memory -----------------------------------------------------------------------
    def encode(self, x):
        """float64 -> raw word, by the object's rounding (host side, overflow still counted)."""
        before = self.status.overflows
        r = fixed.from_float(np.asarray(x, dtype=np.float64) if np.ndim(x) else float(x),
                             self.q, self.rounding, self.overflow, self.status)
        self._sync(before)
        return r

    def decode(self, word):
        return fixed.to_float(word, self.q)

    def const(self, x):
        self.count("LDI", self._words)
        return self.encode(x)

    def load(self, word):
        self.count("LDI", self._words)
        return word

    def store(self, v, name=None):
        """The memory word of register ``v``; ``name`` (a variable name, or one per row of a
        lane-stacked word) applies that variable's format (module docstring)."""
        if name is None:
            self.count("STI", self._words)
            return v
        names = (name,) if isinstance(name, str) else tuple(name)
        for n in names:
            q = self.formats.get(n, self.q)
            self.count("STI", 2 if isinstance(q, Normalised) else -(-q.word // 32))
        return self.requantize(v, name)

    def requantize(self, v, name):
        """``v`` through variable ``name``'s format (or one name per row) and back into the
        working format: the two shifts of a named store, without its STI."""
        if not isinstance(name, str):
            return np.stack([self.requantize(row, n) for row, n in zip(v, name)]) \
                if len(name) else v
        qv = self.formats.get(name)
        if qv is None:
            return v
        if isinstance(qv, Normalised):
            for mnemonic, n in fixed_ops.normalise_ops(self.q).items():
                self.count(mnemonic, n)
            status = fixed.FixedStatus()
            r = fixed.normalise(v, self.q, qv, self.rounding, status)
            if status.overflows:
                self.var_overflows[name] += status.overflows
                self.events["overflow"] += status.overflows
            return r
        for ops in (fixed_ops.quantize_ops(self.q.word, self.q.frac, qv, self.rounding,
                                           Overflow.SATURATE),
                    fixed_ops.quantize_ops(qv.word, qv.frac, self.q, self.rounding,
                                           Overflow.SATURATE)):
            for mnemonic, n in ops.items():
                self.count(mnemonic, n)
        status = fixed.FixedStatus()
        word = fixed.quantize(v, self.q.frac, qv, self.rounding, Overflow.SATURATE, status)
        r = fixed.quantize(word, qv.frac, self.q, self.rounding, Overflow.SATURATE, status)
        if status.overflows:
            self.var_overflows[name] += status.overflows
            self.events["overflow"] += status.overflows
        return r

    def to_float(self, v):
        return fixed.to_float(v, self.q)

    # ---- arithmetic ---------------------------------------------------------------------
    def add(self, a, b):
        return self._op("add", fixed.add, a, b, self.q, self.overflow)

    def sub(self, a, b):
        return self._op("sub", fixed.sub, a, b, self.q, self.overflow)

    def mul(self, a, b):
        return self._op("mul", fixed.mul, a, b, self.q, self.q, self.q, self.rounding,
                        self.overflow)

    def neg(self, a):
        return self._op("neg", fixed.neg, a, self.q, self.overflow)

    def abs(self, a):
        """|a|: NEGI under a sign test (only the most negative value overflows)."""
        return self.where(self.lt(a, 0), self.neg(a), a)

    def lt(self, a, b):
        self._charge("cmp")
        return _as_bool(fixed.compare(a, b, self.q) < 0)

    def is_zero(self, a):
        self._charge("cmp")
        return _as_bool(np.asarray(a) == 0)

    def where(self, cond, a, b):
        self.count("LDIcond", self._words)
        if isinstance(cond, np.ndarray) or isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return np.where(cond, a, b).astype(np.int64)
        return a if cond else b

    def fix(self, a):
        """floor(a) as int32: an arithmetic right shift by the fraction length, saturated."""
        self.count("ASH", self._words)
        i = fixed.shift_right(a, self.q.frac, QFormat(self.q.word, 0), Rounding.FLOOR) \
            if self.q.frac > 0 else a
        clipped = np.clip(i, -(2**31), 2**31 - 1)
        n = int(np.count_nonzero(np.asarray(clipped) != np.asarray(i)))
        if n:
            self.events["overflow"] += n
        return clipped if np.ndim(clipped) else int(clipped)

    def float_(self, i):
        """int -> Q: a left shift by the fraction length (overflow counted)."""
        self.count("ASH", self._words)
        before = self.status.overflows
        r = fixed.quantize(i, 0, self.q, Rounding.FLOOR, self.overflow, self.status)
        self._sync(before)
        return r

    # ---- elementary routines that form no intermediate beyond their result ----------------
    def sqrt(self, a):
        """sqrt(a) from the normalised mantissa (dsp.formats.elementary.sqrt_normalised)."""
        return elementary.sqrt_normalised(self, a)

    def asinh(self, a):
        """asinh(a) with ln|a| split off above 1 (dsp.formats.elementary.asinh_normalised)."""
        return elementary.asinh_normalised(self, a)

    # ---- exponent hooks for dsp.formats.elementary ---------------------------------------------
    def split_exp(self, a):
        """a = m 2**e, m in [1, 2) for a > 0: FLOAT, PUSHF, POP, ASH (exponent), ASH (shift)."""
        for op in ("FLOAT", "PUSHF", "POP", "ASH", "ASH"):
            self.count(op)
        e = np.asarray(_bit_length(a), dtype=np.int64) - 1 - self.q.frac
        m = self._shift(a, -e)
        return m, (e if e.ndim else int(e))

    def scale2(self, a, n):
        """a * 2**n by an arithmetic shift (ASH), per element; overflow counted."""
        self.count("ASH", self._words)
        return self._shift(a, n)

    def _shift(self, a, n):
        """a * 2**n with the object's rounding and overflow; n scalar or per element."""
        n = np.asarray(n, dtype=np.int64)
        before = self.status.overflows
        if n.ndim == 0:
            r = fixed.quantize(a, self.q.frac - int(n), self.q, self.rounding, self.overflow,
                               self.status)
        else:
            r = np.zeros(np.broadcast(np.asarray(a), n).shape, dtype=np.int64)
            a_b = np.broadcast_to(np.asarray(a, dtype=np.int64), r.shape)
            for k in np.unique(n):
                sel = n == k
                r[sel] = fixed.quantize(np.ascontiguousarray(a_b[sel]), self.q.frac - int(k),
                                        self.q, self.rounding, self.overflow, self.status)
        self._sync(before)
        return r


def _bit_length(a):
    """Bit length of positive raw values, exactly (int64 arrays or Python ints)."""
    if not isinstance(a, np.ndarray):
        return max(int(a), 1).bit_length()
    v = np.maximum(a.astype(np.int64), 1)
    e = np.frexp(v.astype(np.float64))[1].astype(np.int64)   # may be one too big near 2**k
    too_big = np.left_shift(np.int64(1), np.minimum(e - 1, 62)) > v
    return e - too_big.astype(np.int64)


def _as_bool(x):
    return x if np.ndim(x) else bool(x)
