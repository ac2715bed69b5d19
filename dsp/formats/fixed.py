# fixed.py - integer-backed signed fixed point (Q formats), exact rounding, counted overflow
"""Signed two's-complement fixed point on plain integers.

A value is a *raw* integer ``r`` in a :class:`QFormat` ``Q(word, frac)``; it means
``r * 2**-frac``. Raws are Python ints (scalar path) or numpy ``int64`` arrays
(batch path, elementwise, identical results). Every rounding decision is made on
integers: no float and no fxpmath is ever in the loop.

Conventions
-----------
- ``Qm.n``: ``m`` integer bits *including the sign bit*, ``n`` fraction bits,
  ``word = m + n`` (2..64). ``n`` may be negative or exceed ``word``.
- Exact by default: a product of ``Q(wa, fa)`` and ``Q(wb, fb)`` is exact in
  ``Q(wa + wb, fa + fb)``; it becomes a stored value only through an explicit
  requantize step (``quantize``) with a named :class:`Rounding` and
  :class:`Overflow`.
- Overflow is never silent: each op counts the elements that left the
  destination range into an optional :class:`FixedStatus`.
- Intermediates that could leave int64 (products wider than 64 bits, right
  shifts by 63 bits or more) are computed in Python ints (``object`` arrays) and brought
  back to ``int64`` at the end; 64-bit sums use a modular add with an explicit
  carry-out test.
- The TMS320C3x integer instructions of these ops are counted in
  ``dsp.formats.fixed_ops``.

See ``docs/arithmetic-fixed.md`` for the tie tables and the C3x derivations.
"""

from __future__ import annotations

import enum
import functools
import math
import re
from collections import Counter
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

__all__ = [
    "QFormat", "Rounding", "Overflow", "FixedStatus",
    "quantize", "from_float", "to_float", "format_raw", "product_format",
    "add", "sub", "neg", "mul", "mac", "shift_left", "shift_right", "compare",
    "Normalised", "normalise",
]

_U64 = np.uint64
_QNAME = re.compile(r"\s*[qQ](-?\d+)\.(-?\d+)\s*")


@dataclass(frozen=True)
class QFormat:
    """Signed two's-complement format ``Qm.n``, ``word = m + n``.

    Parameters
    ----------
    word : int
        Total bits including the sign, 2..64.
    frac : int
        Fraction bits (any integer; the LSB weighs ``2**-frac``).
    """

    word: int
    frac: int

    def __post_init__(self) -> None:
        if not (_is_int(self.word) and 2 <= self.word <= 64):
            raise ValueError(f"QFormat word must be an int in 2..64, got {self.word!r}")
        if not _is_int(self.frac):
            raise ValueError(f"QFormat frac must be an int, got {self.frac!r}")

    @classmethod
    def parse(cls, text: str) -> QFormat:
        """Build from ``"q1.31"`` / ``"Q16.16"`` (m counts the sign)."""
        match = _QNAME.fullmatch(text)
        if match is None:
            raise ValueError(f"not a Q format: {text!r} (expected e.g. 'q1.31')")
        m, n = int(match.group(1)), int(match.group(2))
        return cls(m + n, n)

    @property
    def int_bits(self) -> int:
        """Integer bits ``m`` including the sign bit."""
        return self.word - self.frac

    @functools.cached_property
    def min_raw(self) -> int:
        """Most negative raw integer, ``-2**(word-1)``."""
        return -(1 << (self.word - 1))

    @functools.cached_property
    def max_raw(self) -> int:
        """Most positive raw integer, ``2**(word-1) - 1``."""
        return (1 << (self.word - 1)) - 1

    @property
    def lsb(self) -> Fraction:
        """Weight of one LSB, exactly ``2**-frac``."""
        return Fraction(2) ** -self.frac

    @property
    def lsb_float(self) -> float:
        """Weight of one LSB as a float."""
        return math.ldexp(1.0, -self.frac)

    def __str__(self) -> str:
        return f"Q{self.int_bits}.{self.frac}"


class Rounding(enum.Enum):
    """Rounding rule of a requantize step, named by its tie rule.

    FLOOR: toward -inf (an arithmetic right shift). TOWARD_ZERO: drop the
    fraction of the magnitude. HALF_UP: nearest, ties toward +inf (add half an
    LSB, then shift; the C3x RND rule). HALF_EVEN: nearest, ties to even.
    HALF_AWAY: nearest, ties away from zero.
    """

    FLOOR = "floor"
    TOWARD_ZERO = "toward_zero"
    HALF_UP = "half_up"
    HALF_EVEN = "half_even"
    HALF_AWAY = "half_away"


class Overflow(enum.Enum):
    """What a result outside the destination range becomes."""

    SATURATE = "saturate"
    WRAP = "wrap"


@dataclass
class FixedStatus:
    """Mutable overflow counter shared by a run.

    Attributes
    ----------
    overflows : int
        Elements that left their destination range (saturated or wrapped).
    by_op : Counter
        The same count split by op name (``"add"``, ``"mul"``, ...).
    """

    overflows: int = 0
    by_op: Counter = field(default_factory=Counter)

    def record(self, op: str, count: int) -> None:
        """Add ``count`` overflow events of ``op``."""
        if count:
            self.overflows += count
            self.by_op[op] += count


# ---------------------------------------------------------------- conversions

def quantize(raw, src_frac: int, dst: QFormat, rounding: Rounding,
             overflow: Overflow, status: FixedStatus | None = None):
    """Requantize integers with ``src_frac`` fraction bits to ``dst``.

    Parameters
    ----------
    raw : int or ndarray
        Source integers of any width (object arrays allowed).
    src_frac : int
        Fraction bits of ``raw``.
    dst : QFormat
        Destination format.
    rounding, overflow : Rounding, Overflow
        Rules for dropped bits and for out-of-range results.
    status : FixedStatus, optional
        Receives the overflow count under ``"quantize"``.

    Returns
    -------
    int or ndarray of int64
    """
    y, n = _requant(_prep(raw), src_frac - dst.frac, dst, rounding, overflow)
    return _finish(y, n, status, "quantize")


@dataclass(frozen=True)
class Normalised:
    """A memory word that keeps ``mantissa`` significant bits (two's complement) and its own
    exponent, for a variable one Q format of that word cannot hold (block floating point with a
    block of one word; docs/arithmetic-fixed.md §11)."""

    mantissa: int

    def __post_init__(self) -> None:
        if not 2 <= self.mantissa <= 64:
            raise ValueError(f"mantissa must be 2..64 bits, got {self.mantissa}")

    def __str__(self) -> str:
        return f"M{self.mantissa}E"


def normalise(raw, q: QFormat, m: Normalised, rounding: Rounding,
              status: FixedStatus | None = None):
    """``raw`` (in ``q``) through a :class:`Normalised` word and back into ``q``: each value
    with more than ``m.mantissa - 1`` magnitude bits loses the low bits beyond them, rounded;
    smaller values are kept exactly.  A value rounded past ``q``'s top saturates (counted
    under ``"normalise"``)."""
    x = np.asarray(raw, dtype=np.int64)
    mag = np.where(x < 0, -(x + 1), x)                  # ~x for negatives: the bits to keep
    # bit length by frexp, which may round a magnitude of more than 53 bits up by one bit
    bits = np.minimum(np.frexp(mag.astype(np.float64))[1].astype(np.int64), 63)
    bits -= (np.left_shift(np.int64(1), np.maximum(bits - 1, 0)) > mag) & (bits > 0)
    shift = np.maximum(bits - (m.mantissa - 1), 0)
    out, n = x.copy(), 0
    for s in np.unique(shift):
        if s == 0:
            continue
        sel = shift == s
        y = _round_shift(x[sel], int(s), rounding)
        top = (q.max_raw >> int(s)) if s < 64 else 0
        over = y > top
        n += int(np.count_nonzero(over))
        out[sel] = np.where(over, q.max_raw, y << int(s))
    out = out if np.ndim(raw) else int(out)
    return _finish(out, n, status, "normalise")


def from_float(x, q: QFormat, rounding: Rounding, overflow: Overflow,
               status: FixedStatus | None = None):
    """Quantize float64 value(s); the exact double is rounded.

    Parameters
    ----------
    x : float or ndarray of float
        Finite values; NaN or infinity raises ValueError.
    q, rounding, overflow, status
        As in :func:`quantize` (op name ``"from_float"``).
    """
    if isinstance(x, np.ndarray):
        y, n = _from_float_array(np.asarray(x, dtype=np.float64), q, rounding, overflow)
        return _finish(y, n, status, "from_float")
    if not math.isfinite(x):
        raise ValueError(f"cannot quantize non-finite value {x!r}")
    num, den = float(x).as_integer_ratio()  # den is a power of two: x = num * 2**-e
    y, n = _requant(num, den.bit_length() - 1 - q.frac, q, rounding, overflow)
    return _finish(y, n, status, "from_float")


def to_float(raw, q: QFormat):
    """Value(s) of raw integer(s) as float64 (nearest double)."""
    if isinstance(raw, np.ndarray):
        return np.ldexp(raw.astype(np.float64), -q.frac)
    return math.ldexp(float(int(raw)), -q.frac)


def format_raw(raw: int, q: QFormat) -> str:
    """Bits of a raw scalar, e.g. ``Q(0x40000000, Q1.31)``."""
    digits = -(-q.word // 4)
    return f"Q(0x{int(raw) & ((1 << q.word) - 1):0{digits}X}, {q})"


def product_format(qa: QFormat, qb: QFormat) -> tuple[int, int]:
    """``(word, frac)`` of the exact product: ``(wa + wb, fa + fb)``."""
    return qa.word + qb.word, qa.frac + qb.frac


# ------------------------------------------------------------------------ ops

def add(a, b, q: QFormat, overflow: Overflow, status: FixedStatus | None = None):
    """``a + b`` in format ``q``, fitted per ``overflow``."""
    x, y = _check(a, q), _check(b, q)
    s, n = _fit_sum(x, y, 1, q, overflow)  # Qm.n + Qm.n -> Q(m+1).n -> Qm.n (SAT|WRAP)
    return _finish(s, n, status, "add")


def sub(a, b, q: QFormat, overflow: Overflow, status: FixedStatus | None = None):
    """``a - b`` in format ``q``."""
    x, y = _check(a, q), _check(b, q)
    s, n = _fit_sum(x, y, -1, q, overflow)  # Qm.n - Qm.n -> Q(m+1).n -> Qm.n (SAT|WRAP)
    return _finish(s, n, status, "sub")


def neg(a, q: QFormat, overflow: Overflow, status: FixedStatus | None = None):
    """``-a`` in format ``q`` (only ``-min_raw`` overflows)."""
    x = _check(a, q)
    s, n = _fit_sum(0, x, -1, q, overflow)  # -Qm.n -> Q(m+1).n -> Qm.n (SAT|WRAP)
    return _finish(s, n, status, "neg")


def mul(a, b, qa: QFormat, qb: QFormat, dst: QFormat, rounding: Rounding,
        overflow: Overflow, status: FixedStatus | None = None):
    """Exact product ``a * b``, then requantized into ``dst``.

    ``Q(wa, fa) x Q(wb, fb) -> Q(wa+wb, fa+fb)`` exactly, then shift by
    ``fa + fb - dst.frac`` with ``rounding`` and fit with ``overflow``.
    """
    x, y = _check(a, qa), _check(b, qb)
    p = _product(x, y, qa.word + qb.word)  # Qma.fa x Qmb.fb -> Q(ma+mb).(fa+fb), exact
    r, n = _requant(p, qa.frac + qb.frac - dst.frac, dst, rounding, overflow)  # -> dst
    return _finish(r, n, status, "mul")


def mac(acc, a, b, qacc: QFormat, qa: QFormat, qb: QFormat, rounding: Rounding,
        overflow: Overflow, status: FixedStatus | None = None):
    """``acc + a * b`` in the accumulator format ``qacc``.

    The exact product is rounded once to ``qacc.frac`` (no range check), added
    exactly to ``acc``, and only the sum is fitted to ``qacc`` (one overflow
    check, as a wide adder with saturation at its output).
    """
    z, x, y = _check(acc, qacc), _check(a, qa), _check(b, qb)
    bits = qa.word + qb.word
    p = _product(x, y, bits)
    shift = qa.frac + qb.frac - qacc.frac
    if shift > 0:  # Q(ma+mb).(fa+fb) -> rounding -> Q(ma+mb).facc, no range check
        p = _round_shift(_widen_for_shift(p, shift), shift, rounding)
    elif shift < 0:  # Q(ma+mb).(fa+fb) -> << -> Q(ma+mb).facc, exact
        p = (_lift(p) if bits - shift > 64 else p) << -shift
    s, n = _fit_sum(z, p, 1, qacc, overflow)  # Qacc + product -> exact -> Qacc (SAT|WRAP)
    return _finish(s, n, status, "mac")


def shift_left(a, count: int, q: QFormat, overflow: Overflow,
               status: FixedStatus | None = None):
    """``a * 2**count`` in format ``q``, fitted per ``overflow``."""
    x = _check(a, q)
    y, n = _requant(x, -_count_arg(count), q, Rounding.FLOOR, overflow)  # Qm.n -> Q(m+c).n -> Qm.n
    return _finish(y, n, status, "shift_left")


def shift_right(a, count: int, q: QFormat, rounding: Rounding):
    """``a * 2**-count`` in format ``q``, rounded; it cannot overflow."""
    x = _check(a, q)
    y, _ = _requant(x, _count_arg(count), q, rounding, Overflow.SATURATE)  # Qm.(n+c) -> Qm.n
    return _lower(y)


def compare(a, b, qa: QFormat, qb: QFormat | None = None):
    """Sign of ``a - b`` (-1, 0, 1), exact across formats."""
    qb = qa if qb is None else qb
    x, y = _check(a, qa), _check(b, qb)
    f = max(qa.frac, qb.frac)
    x = _align(x, f - qa.frac, qa.word)  # Qma.fa -> << -> Qma.f, exact
    y = _align(y, f - qb.frac, qb.word)  # Qmb.fb -> << -> Qmb.f, exact
    gt, lt = x > y, x < y
    if isinstance(gt, np.ndarray):
        return gt.astype(np.int64) - lt.astype(np.int64)
    return int(gt) - int(lt)


# ---------------------------------------------------- private: value handling

def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _prep(x):
    """Python int, int64 array, or object array of Python ints."""
    if type(x) is int:
        return x
    if isinstance(x, np.ndarray):
        if x.dtype == object:
            return x
        if x.dtype.kind == "i" or (x.dtype.kind == "u" and x.dtype.itemsize < 8):
            return x.astype(np.int64, copy=False)
        if x.dtype.kind == "u":
            return x.astype(object)
        raise TypeError(f"raw values must be integers, got dtype {x.dtype}")
    if _is_int(x):
        return int(x)
    raise TypeError(f"raw value must be an integer, got {type(x).__name__}")


def _check(x, q: QFormat):
    x = _prep(x)
    if isinstance(x, np.ndarray):
        bad = x.size and (x.min() < q.min_raw or x.max() > q.max_raw)
    else:
        bad = x < q.min_raw or x > q.max_raw
    if bad:
        raise ValueError(f"operand out of range for {q} (raw {q.min_raw}..{q.max_raw})")
    return x


def _is_i64(x) -> bool:
    return isinstance(x, np.ndarray) and x.dtype == np.int64


def _lift(x):
    """int64 array -> object array of Python ints (exact)."""
    return x.astype(object) if _is_i64(x) else x


def _lower(x):
    return x.astype(np.int64) if isinstance(x, np.ndarray) and x.dtype == object else x


def _where(cond, a, b):
    if type(cond) is bool and not isinstance(a, np.ndarray) and not isinstance(b, np.ndarray):
        return a if cond else b
    return np.where(cond, a, b)


def _nonzero(mask) -> int:
    return int(np.count_nonzero(mask)) if isinstance(mask, np.ndarray) else int(bool(mask))


def _finish(y, n: int, status: FixedStatus | None, op: str):
    if status is not None:
        status.record(op, n)
    return _lower(y)


def _count_arg(count: int) -> int:
    if not _is_int(count) or count < 0:
        raise ValueError(f"shift count must be a non-negative int, got {count!r}")
    return int(count)


def _product(x, y, bits: int):
    """Exact product; int64 is safe while |p| <= 2**(bits-2) <= 2**62."""
    if bits > 64 or _has_object(x, y):  # Q(wa+wb) past int64: Python ints
        return _lift(x) * _lift(y)
    return x * y


def _widen_for_shift(x, shift: int):
    return _lift(x) if shift > 62 else x


def _align(x, shift: int, word: int):
    """``x << shift`` exactly (object arrays once past 63 bits)."""
    if shift == 0:
        return x
    return (_lift(x) if word + shift > 63 else x) << shift


# --------------------------------------------------- private: core integer ops

def _round_shift(x, s: int, rounding: Rounding):
    """``x * 2**-s`` rounded, ``s >= 1`` (int64 needs s <= 62)."""
    q = x >> s  # Qm.(n+s) -> floor -> Qm.n
    if rounding is Rounding.FLOOR:
        return q
    rem, half = x & ((1 << s) - 1), 1 << (s - 1)  # 0 <= rem < 2**s
    if rounding is Rounding.HALF_UP:
        up = rem >= half
    elif rounding is Rounding.TOWARD_ZERO:
        up = (rem != 0) & (q < 0)
    elif rounding is Rounding.HALF_EVEN:
        up = (rem > half) | ((rem == half) & ((q & 1) == 1))
    else:  # HALF_AWAY
        up = (rem > half) | ((rem == half) & (q >= 0))
    return _where(up, q + 1, q)


def _requant(x, shift: int, dst: QFormat, rounding: Rounding, overflow: Overflow):
    """Shift right by ``shift`` (left if < 0) into ``dst``: (raw, n)."""
    if shift > 0:
        return _fit(_round_shift(_widen_for_shift(x, shift), shift, rounding), dst, overflow)
    if shift < 0 and _is_i64(x):
        return _shl_fit64(x, -shift, dst, overflow)
    if shift == 0:
        return _fit(x.copy() if isinstance(x, np.ndarray) else x, dst, overflow)
    return _fit(x << -shift, dst, overflow)  # Q.n -> << -> Q.(n-shift), exact Python ints


def _fit(x, q: QFormat, overflow: Overflow):
    """Fit exact integers into ``q``: (raw, overflow count)."""
    return _select(x, q, overflow, x > q.max_raw, x < q.min_raw)


def _select(v, q: QFormat, overflow: Overflow, hi, lo):
    """Saturate or wrap ``v`` (exact mod 2**64) where hi/lo flag."""
    n = _nonzero(hi) + _nonzero(lo)
    if overflow is Overflow.SATURATE:
        return _where(hi, q.max_raw, _where(lo, q.min_raw, v)), n
    return (_wrap(v, q.word) if n else v), n


def _wrap(v, word: int):
    """Two's-complement wrap to ``word`` bits."""
    if _is_i64(v):
        up = _U64(64 - word)  # keep the low `word` bits, sign-extend from bit word-1
        return (v.view(_U64) << up).view(np.int64) >> np.int64(64 - word)
    half = 1 << (word - 1)
    return ((v + half) & ((1 << word) - 1)) - half


def _shl_fit64(x, k: int, q: QFormat, overflow: Overflow):
    """int64 ``x << k`` fitted to ``q`` without leaving int64."""
    hi = x > (q.max_raw >> k)
    lo = x < -((-q.min_raw) >> k)  # x << k < min  <=>  x < ceil(min / 2**k)
    if k >= 64:
        shifted = np.zeros_like(x)
    else:
        shifted = (x.view(_U64) << _U64(k)).view(np.int64)  # Q.n -> << k -> Q.(n+k) mod 2**64
    return _select(shifted, q, overflow, hi, lo)


def _fit_sum(x, y, sign: int, q: QFormat, overflow: Overflow):
    """Fit ``x + sign*y`` into ``q`` (int64: modular add + carry-out)."""
    if not (_is_i64(x) or _is_i64(y)) or _has_object(x, y):
        return _fit(_lift(x) + sign * _lift(y), q, overflow)
    xa, ya = np.asarray(x, dtype=np.int64), np.asarray(y, dtype=np.int64)
    if sign > 0:
        s = (xa.view(_U64) + ya.view(_U64)).view(np.int64)
        wrapped = ((xa ^ s) & (ya ^ s)) < 0  # the 65-bit sum left int64
    else:
        s = (xa.view(_U64) - ya.view(_U64)).view(np.int64)
        wrapped = ((xa ^ ya) & (xa ^ s)) < 0
    hi = np.where(wrapped, xa >= 0, s > q.max_raw)  # when wrapped, x has the true sign
    lo = np.where(wrapped, xa < 0, s < q.min_raw)
    return _select(s, q, overflow, hi, lo)


def _has_object(*xs) -> bool:
    return any(isinstance(x, np.ndarray) and x.dtype == object for x in xs)


def _from_float_array(x: np.ndarray, q: QFormat, rounding: Rounding, overflow: Overflow):
    """Exact float64 -> raw via ``x = mant * 2**t``, 53-bit ``mant``."""
    if not np.all(np.isfinite(x)):
        raise ValueError("cannot quantize non-finite values")
    m, e = np.frexp(x)
    mant = (m * 2.0 ** 53).astype(np.int64)  # exact: |m| in [0.5, 1)
    t = e.astype(np.int64) - 53 + q.frac  # raw = mant * 2**t
    s = np.minimum(-t, 55)  # |mant| < 2**53: shifts past 55 all round alike
    right = _round_shift(mant, np.maximum(s, 1), rounding)
    k = np.clip(t, 0, 63).astype(_U64)
    left = np.where(t > 63, 0, (mant.view(_U64) << k).view(np.int64))  # mod 2**64; exact if t <= 10
    v = np.where(t < 0, right, left)
    huge = (t > 10) & (mant != 0)  # |mant| >= 2**52, so |true raw| >= 2**63
    hi = np.where(huge, mant > 0, v > q.max_raw)
    lo = np.where(huge, mant < 0, v < q.min_raw)
    return _select(v, q, overflow, hi, lo)
