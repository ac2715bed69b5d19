"""Bit-exact TMS320C3x floating point: 32-bit memory words and 40-bit register images.

The chip's formats and operations as TI SPRU031 §5.3-§5.9 describe them, with the project's
decisions where TI is silent (docs/arithmetic-c3x.md: T1-T6, X1, U1-U3).  The format and
every rounding rule are documented in ``docs/arithmetic-c3x.md``.

Representation
--------------
* memory word: unsigned 32-bit int, ``e[31:24] s[23] f[22:0]``;
* register image: int ``(e & 0xFF) << 32 | man32``, ``man32 = s[31] f[30:0]`` (40 bits);
* value of a register: ``M * 2**(e - 31)`` with the Q2.31 mantissa
  ``M = (s ? -2**32 : 2**31) + f``; ``e == -128`` is zero.

Layers
------
The algorithms are written once, as numba ``@njit`` kernels on int64 scalars on the unpacked
register (M, e) -- ``addf_u(am, ae, bm, be) -> (M, e, st)`` and the other ``*_u`` kernels, the
one implementation of each operation -- so that other compiled code calls them directly: the
generated firmware code (dsp.trace.codegen) keeps M and e in registers from operation to
operation.  ``addf_st(a, b) -> (reg, st)`` and the other ``*_st`` kernels take and return register
images (unpack, the ``*_u`` kernel, pack) with the status bits (ST started from 0); the flagless
``*_k`` kernels return one value.  The public functions (``addf``, ``stf``, ...) take
Python ints or numpy integer arrays (elementwise, broadcast) and run the same kernels.  Array
results are ``int64`` arrays: register images, memory words (values in ``[0, 2**32)``), FIX
integers (signed) and status words alike; ``decode`` returns ``float64``.

Q notation: ``Qi.f`` is a two's-complement number with ``i`` integer bits (sign included) and
``f`` fraction bits; every shift is annotated with its Q transition.
"""

import math

import numpy as np
from numba import njit, vectorize
from numba.cpython.unsafe.numbers import leading_zeros
from numba.extending import overload

__all__ = [
    # status bits
    "ST_C", "ST_V", "ST_Z", "ST_N", "ST_UF", "ST_LV", "ST_LUF",
    # special images and words
    "ZERO", "SAT_POS", "SAT_NEG", "SAT_POS_SINGLE", "WORD_ZERO", "WORD_MAX", "WORD_MIN",
    "ENCODE_MODES",
    # public functions (scalars or arrays)
    "ldf", "stf", "ldf_imm", "addf", "subf", "mpyf", "negf", "absf", "rnd", "norm", "cmpf",
    "fix", "float_", "encode", "decode", "decode_reg", "from_ieee32_bits", "to_ieee32_bits",
    # compiled scalar kernels
    "ldf_st", "ldf_imm_st", "addf_st", "subf_st", "mpyf_st", "negf_st", "absf_st", "rnd_st",
    "norm_st", "cmpf_st", "fix_st", "float_st", "stf_k", "encode_k", "decode_k",
    "decode_reg_k", "from_ieee32_bits_k", "to_ieee32_bits_k",
]

ST_C, ST_V, ST_Z, ST_N, ST_UF, ST_LV, ST_LUF = 0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40

ZERO = 0x80_00000000             # canonical zero register (e = -128)
SAT_POS = 0x7F_7FFFFFFF          # most positive extended, (2 - 2**-31) * 2**127
SAT_NEG = 0x7F_80000000          # most negative, -2**128
SAT_POS_SINGLE = 0x7F_7FFFFF00   # most positive single, as RND saturates [TI 13-202]
WORD_ZERO = 0x80000000
WORD_MAX = 0x7F7FFFFF            # (2 - 2**-23) * 2**127
WORD_MIN = 0x7F800000            # -2**128

ENCODE_MODES = {"rnd": 0, "away": 1, "rne": 2, "trunc": 3}
"""Tie rules of ``encode``: TI RND (ties to +inf), GNU as (away), GCC c4x (even), MAME (trunc)."""

_M32 = 0xFFFFFFFF
_M40 = 0xFF_FFFFFFFF
_OVF = ST_V | ST_LV
_UNF = ST_UF | ST_LUF | ST_Z

_JIT = {"cache": True, "nogil": True}
# MPYF, RND, LDF and STF are inlined into the compiled code that calls them (else LLVM calls
# them: each result goes through memory on the tape's dependency path); ADDF/SUBF stay calls
# (inlined too, the firmware's tape ran slower).  Measurements: docs/fast_path.md "Speed".
_HOT = {**_JIT, "forceinline": True}
# signatures of the public kernels: int64 only, so no caller can compile an unsigned variant
_R1 = "UniTuple(int64, 2)(int64)"
_R2 = "UniTuple(int64, 2)(int64, int64)"
_S2 = "int64(int64, int64)"
_W1 = "int64(int64)"
_D1 = "float64(int64)"
_E = "int64(float64, int64)"


# ---------------------------------------------------------------------------------------------
# field helpers


@njit(**_JIT)
def _sext32(x):
    """Low 32 bits of x as a signed int."""
    return ((x & _M32) ^ 0x80000000) - 0x80000000


@njit(**_JIT)
def _exp(r):
    """Signed exponent, bits 39..32 of a register image."""
    return (((r >> 32) & 0xFF) ^ 0x80) - 0x80


@njit(**_JIT)
def _man(r):
    """Q2.31 mantissa M of a register image.

    The implied bit is restored [TI §5.3]: s = 0 gives +1 + f in [2**31, 2**32), s = 1 gives
    -2 + f in [-2**32, -2**31); both are the sign-extended man32 with bit 31 flipped.
    """
    return _sext32(r) ^ 0x80000000


@njit(**_JIT)
def _pack(m, e):
    """Register image from a normalized Q2.31 mantissa and exponent (the inverse of _man:
    bit 31 flipped back, the low 32 bits kept)."""
    return ((e & 0xFF) << 32) | ((m ^ 0x80000000) & _M32)


def _bitlen(t):
    """Bit length of t >= 0 (t < 2**63); Python's int.bit_length outside compiled code."""
    return int(t).bit_length()


@overload(_bitlen, jit_options=_JIT)
def _bitlen_compiled(t):
    """In compiled code: 64 - count-leading-zeros, branch-free (LZCNT/BSR) instead of a search
    whose data-dependent branches mispredict; the Python path above is its cross-check."""
    def impl(t):
        return 64 - leading_zeros(t)
    return impl


_ZERO_M = 0x80000000             # M of ZERO (mantissa field 0)
_SAT_POS_M, _SAT_NEG_M = 0xFFFFFFFF, -0x100000000     # M of SAT_POS, SAT_NEG (e = 127)
_SAT_SINGLE_M = 0xFFFFFF00       # M of SAT_POS_SINGLE
_U3 = "UniTuple(int64, 3)"


@njit(**_HOT)
def _unpack(r):
    """(M, e) of a register image: the form the operations below work on."""
    return _man(r), _exp(r)


@njit(**_HOT)
def _norm_u(s, e):
    """norm(S, E) (docs/arithmetic-c3x.md): S * 2**(E-31), S != 0 -> (M, e, st).

    Shifts S to 32 significant bits (sign excluded), right shifts by floor, then saturates on
    exponent overflow and flushes to zero on underflow [TI Fig. 5-16/5-17].
    """
    k = _bitlen(s ^ (s >> 63)) - 32      # magnitude bits beyond Q2.31
    if k > 0:
        s >>= k                          # Q(2+k).31 -> Q2.31 (floor)
    else:
        s <<= -k                         # Q(2+k).31 -> Q2.31 (exact)
    e += k
    if e > 127:
        if s < 0:
            return _SAT_NEG_M, 127, _OVF | ST_N
        return _SAT_POS_M, 127, _OVF
    if e < -127:
        return _ZERO_M, -128, _UNF
    if s < 0:
        return s, e, ST_N
    return s, e, 0


@njit(**_JIT)
def _normalize(s, e):
    """norm(S, E) as a register image and its status bits (:func:`_norm_u`)."""
    m, e, st = _norm_u(s, e)
    return _pack(m, e), st


@njit(**_JIT)
def _is_zero(r):
    """True when the exponent is -128, whatever the mantissa (U2)."""
    return (r & 0xFF_00000000) == 0x80_00000000


@njit(**_HOT)
def _copy_u(m, e):
    """An operand passed through, with its flags (U2: ZERO if zero)."""
    if e == -128:
        return _ZERO_M, -128, ST_Z
    if m < 0:
        return m, e, ST_N
    return m, e, 0


# ---------------------------------------------------------------------------------------------
# compiled scalar kernels on unpacked registers (M, e) -> (M, e, st): the one implementation of
# each operation.  The register-image kernels further down unpack, call them and pack; compiled
# code that keeps M and e in registers between operations (dsp.trace.codegen) calls them
# directly.


@njit(_U3 + "(int64)", **_HOT)
def ldf_u(w):
    """LDF mem32 -> R, exact.

    ``man = w[23:0] << 8``; N, Z; V = UF = 0 [TI §5.3, ch. 13 LDF].
    """
    e = (((w >> 24) & 0xFF) ^ 0x80) - 0x80
    m = _sext32((w & 0xFFFFFF) << 8) ^ 0x80000000     # Q2.23 -> Q2.31 (exact)
    if e == -128:
        return m, e, ST_Z                # the raw bits are kept (a copy); N = 0 for zero
    if w & 0x800000:
        return m, e, ST_N
    return m, e, 0


@njit("int64(int64, int64)", **_HOT)
def stf_u(m, e):
    """STF R -> mem32, truncating.

    Drop the 8 mantissa LSBs (truncation = floor) [TI §5.3].
    """
    return ((e & 0xFF) << 24) | (((m ^ 0x80000000) & _M32) >> 8)   # Q2.31 -> Q2.23 (floor)


@njit("int64(int64)", **_HOT)
def stored_u(m):
    """M of LDF(STF(R)): the 8 LSBs floored away, e unchanged (a stored word loaded back)."""
    return m & -0x100


@njit(_U3 + "(int64, int64, int64, int64)", **_JIT)
def addf_u(am, ae, bm, be):
    """ADDF3 a + b.

    Align the smaller-exponent mantissa by floor, add, normalize [TI §5.6, Fig. 5-17].
    """
    if ae == -128:
        return _copy_u(bm, be)
    if be == -128:
        return _copy_u(am, ae)
    if ae < be:
        am, ae, bm, be = bm, be, am, ae
    d = ae - be
    if d >= 32:
        return _copy_u(am, ae)           # U1: the smaller operand is lost entirely
    s = am + (bm >> d)                   # Q2.31 at 2**ea -> Q3.31, b aligned by floor
    if s == 0:
        return _ZERO_M, -128, ST_Z       # T1: exact cancellation is no underflow
    return _norm_u(s, ae)


@njit(_U3 + "(int64, int64)", **_JIT)
def negf_u(am, ae):
    """NEGF -a.

    Exact negation, renormalized (may overflow, T3, or underflow, T4) [TI ch. 13 NEGF].
    """
    if ae == -128:
        return _ZERO_M, -128, ST_Z
    return _norm_u(-am, ae)


@njit(_U3 + "(int64, int64, int64, int64)", **_JIT)
def subf_u(am, ae, bm, be):
    """SUBF3 a - b.

    Align by floor first, then subtract (U3); 0 - b = NEGF(b) (T2) [TI §5.6].
    """
    if be == -128:
        return _copy_u(am, ae)
    if ae == -128:
        return negf_u(bm, be)
    if ae >= be:
        if ae - be >= 32:
            return _copy_u(am, ae)       # U1
        s = am - (bm >> (ae - be))       # Q2.31 - Q2.31 (b floored) -> Q3.31
        e = ae
    else:
        if be - ae >= 32:
            return negf_u(bm, be)        # U1 (through NEGF: T3 applies)
        s = (am >> (be - ae)) - bm       # Q2.31 (a floored) - Q2.31 -> Q3.31
        e = be
    if s == 0:
        return _ZERO_M, -128, ST_Z       # T1
    return _norm_u(s, e)


@njit("int64(int64, int64, int64, int64)", **_JIT)
def cmpf_u(am, ae, bm, be):
    """CMPF: status bits of a - b.

    The status bits of SUBF3 a - b; no result is written [TI §5.6, ch. 13 CMPF].
    """
    return subf_u(am, ae, bm, be)[2]


@njit(_U3 + "(int64, int64, int64, int64)", **_HOT)
def mpyf_u(am, ae, bm, be):
    """MPYF3 a * b.

    24x24-bit product of the truncated mantissas, normalized [TI §5.5, Fig. 5-16].
    """
    if ae == -128 or be == -128:
        return _ZERO_M, -128, ST_Z
    p = (am >> 8) * (bm >> 8)            # Q2.31 -> Q2.23 (floor) each; Q2.23 x Q2.23 -> Q4.46
    return _norm_u(p, ae + be - 15)      # Q4.46 read as Q.31 at exponent ea+eb-15


@njit(_U3 + "(int64, int64)", **_JIT)
def absf_u(am, ae):
    """ABSF |a|.

    Exact |value|; |-2**128| overflows to SAT_POS with V [TI ch. 13 ABSF].
    """
    if ae == -128:
        return _ZERO_M, -128, ST_Z
    return _norm_u(abs(am), ae)


@njit(_U3 + "(int64, int64)", **_HOT)
def rnd_u(am, ae):
    """RND to single precision.

    Round to a single mantissa, nearest, ties to +inf; Z unchanged [TI §5.8, 13-202].
    """
    if ae == -128:
        return _ZERO_M, -128, ST_UF | ST_LUF     # a zero source underflows
    m = (am + 0x80) >> 8                 # Q2.31 -> Q2.23 (nearest, ties to +inf; X1 included)
    rm, re, st = _norm_u(m << 8, ae)     # Q2.23 -> Q2.31 (exact); a carry renormalizes
    if st & ST_V:
        rm = _SAT_SINGLE_M               # only a positive carry at e = 127 can overflow
    return rm, re, st & ~ST_Z


@njit("UniTuple(int64, 2)(int64, int64)", **_JIT)
def fix_u(am, ae):
    """FIX: floor to int32 -> (int, st).

    floor(value); exponents above 30 saturate; UF = 0 [TI §5.9, 13-99].
    """
    if ae == -128:
        return 0, ST_Z
    if ae > 30:
        if am < 0:
            return -0x80000000, _OVF | ST_N
        return 0x7FFFFFFF, _OVF
    i = am >> min(31 - ae, 63)           # Q2.31 at 2**e -> integer (floor)
    if i < 0:
        return i, ST_N
    if i == 0:
        return i, ST_Z
    return i, 0


@njit(_U3 + "(int64)", **_JIT)
def float_u(i):
    """FLOAT: int32 -> R.

    The low 32 bits of i as int32, exact; 0 -> ZERO; V = UF = 0 [TI ch. 13 FLOAT].
    """
    i = _sext32(i)
    if i == 0:
        return _ZERO_M, -128, ST_Z
    return _norm_u(i, 31)                # integer = Q32.0 read as Q.31 at exponent 31


# ---------------------------------------------------------------------------------------------
# compiled scalar kernels on register images (reg, st): the operations above, unpacked and packed


@njit(_R1, **_HOT)
def ldf_st(w):
    """LDF mem32 -> R (:func:`ldf_u`)."""
    m, e, st = ldf_u(w)
    return _pack(m, e), st


@njit(_R1, **_JIT)
def ldf_imm_st(u):
    """LDF #imm16: short-immediate float -> R.

    4-bit exponent, ``e == -8`` is zero whatever the fraction (T6) [TI §5.3].
    """
    u &= 0xFFFF
    e = ((u >> 12) ^ 0x8) - 0x8
    if e == -8:
        return ZERO, ST_Z
    r = ((e & 0xFF) << 32) | ((u & 0xFFF) << 20)    # Q2.11 -> Q2.31 (exact)
    if u & 0x800:
        return r, ST_N
    return r, 0


@njit(_W1, **_HOT)
def stf_k(r):
    """STF R -> mem32 (:func:`stf_u`)."""
    return stf_u(*_unpack(r))


@njit(_R2, **_JIT)
def addf_st(a, b):
    """ADDF3 a + b -> (reg, st) (:func:`addf_u`)."""
    m, e, st = addf_u(*_unpack(a), *_unpack(b))
    return _pack(m, e), st


@njit(_R1, **_JIT)
def negf_st(a):
    """NEGF -a -> (reg, st) (:func:`negf_u`)."""
    m, e, st = negf_u(*_unpack(a))
    return _pack(m, e), st


@njit(_R2, **_JIT)
def subf_st(a, b):
    """SUBF3 a - b -> (reg, st) (:func:`subf_u`)."""
    m, e, st = subf_u(*_unpack(a), *_unpack(b))
    return _pack(m, e), st


@njit(_S2, **_JIT)
def cmpf_st(a, b):
    """CMPF: status bits of a - b (:func:`cmpf_u`)."""
    return cmpf_u(*_unpack(a), *_unpack(b))


@njit(_R2, **_HOT)
def mpyf_st(a, b):
    """MPYF3 a * b -> (reg, st) (:func:`mpyf_u`)."""
    m, e, st = mpyf_u(*_unpack(a), *_unpack(b))
    return _pack(m, e), st


@njit(_R1, **_JIT)
def absf_st(a):
    """ABSF |a| -> (reg, st) (:func:`absf_u`)."""
    m, e, st = absf_u(*_unpack(a))
    return _pack(m, e), st


@njit(_R1, **_HOT)
def rnd_st(a):
    """RND to single precision -> (reg, st) (:func:`rnd_u`)."""
    m, e, st = rnd_u(*_unpack(a))
    return _pack(m, e), st


@njit(_R1, **_JIT)
def norm_st(a):
    """NORM of an unnormalized mantissa -> (reg, st).

    Mantissa as a plain Q1.31 number (no implied bit), normalized (T5) [TI §5.7, 13-182].

    A zero mantissa gives ZERO with Z; an exponent underflow (including every ``e == -128``
    source with a nonzero mantissa) gives ZERO with UF and LUF, Z = 0 [TI 13-182].
    """
    a &= _M40
    m = _sext32(a)                       # Q1.31, implied bit = sign bit
    if m == 0:
        return ZERO, ST_Z
    r, st = _normalize(m, _exp(a))       # left shifts only: Q1.31 -> Q2.31
    return r, st & ~ST_Z


@njit(_R1, **_JIT)
def fix_st(a):
    """FIX: floor to int32 -> (int, st) (:func:`fix_u`)."""
    return fix_u(*_unpack(a))


@njit(_R1, **_JIT)
def float_st(i):
    """FLOAT: int32 -> (reg, st) (:func:`float_u`)."""
    m, e, st = float_u(i)
    return _pack(m, e), st


@njit(**_JIT)
def _round_shift(n, neg, sh, mode):
    """Round +-n / 2**sh to an integer (n >= 0, mode: ENCODE_MODES)."""
    half = 1 << (sh - 1)
    v = -n if neg else n
    if mode == 0:                        # TI RND: ties toward +inf
        return (v + half) >> sh
    if mode == 1:                        # GNU as: ties away from zero
        q = (n + half) >> sh
    elif mode == 2:                      # GCC c4x: ties to even
        q = v >> sh
        rem = v - (q << sh)
        if rem > half or (rem == half and (q & 1)):
            q += 1
        return q
    else:                                # MAME: magnitude truncated
        q = n >> sh
    return -q if neg else q


@njit(_E, **_JIT)
def encode_k(x, mode):
    """Nearest single word to a double.

    Saturates above the range, flushes below [TI §5.3, 13-202].

    NaN maps like an IEEE NaN in TI Table 5-1 (by its sign); the Python wrapper rejects it.
    """
    if x != x or math.isinf(x):
        return WORD_MIN if math.copysign(1.0, x) < 0 else WORD_MAX
    if x == 0.0:
        return WORD_ZERO
    fr, ex = math.frexp(abs(x))          # |x| = fr * 2**ex, fr in [0.5, 1)
    n = int(math.ldexp(fr, 53))          # |x| = n * 2**(ex-53), n < 2**53 exact
    e = ex - 1
    q = _round_shift(n, x < 0.0, 29, mode)    # Q.53 -> Q2.23 at exponent e (rounded)
    if q == 0x1000000:
        q, e = 0x800000, e + 1           # +2 * 2**e -> +1 * 2**(e+1)
    elif q == -0x800000:
        q, e = -0x1000000, e - 1         # -1 * 2**e -> -2 * 2**(e-1)
    if e > 127:
        return WORD_MIN if q < 0 else WORD_MAX
    if e < -127:
        return WORD_ZERO
    w = ((e & 0xFF) << 24) | (q & 0x7FFFFF)
    if q < 0:
        w |= 0x800000
    return w


@njit(_D1, **_JIT)
def decode_k(w):
    """Exact value of a single word (24 bits fit a double)."""
    w &= _M32
    e = ((w >> 24) ^ 0x80) - 0x80
    if e == -128:
        return 0.0
    f = w & 0x7FFFFF
    m = f - 0x1000000 if w & 0x800000 else f + 0x800000    # Q2.23 mantissa
    return math.ldexp(float(m), e - 23)


@njit(_D1, **_JIT)
def decode_reg_k(r):
    """Exact value of a register image (32 bits fit a double)."""
    r &= _M40
    if _is_zero(r):
        return 0.0
    return math.ldexp(float(_man(r)), _exp(r) - 31)


@njit(_W1, **_JIT)
def from_ieee32_bits_k(u):
    """IEEE-754 single bits -> C3x single word.

    TI Table 5-1, an exact bit mapping [TI §5.4].
    """
    u &= _M32
    neg = u >> 31
    ei = (u >> 23) & 0xFF
    f = u & 0x7FFFFF
    if ei == 0:
        return WORD_ZERO                 # zero and denormals
    if ei == 255:
        return WORD_MIN if neg else WORD_MAX
    if not neg:
        return (((ei - 127) & 0xFF) << 24) | f
    if f == 0:
        return (((ei - 128) & 0xFF) << 24) | 0x800000    # -2**k = -2 * 2**(k-1)
    return (((ei - 127) & 0xFF) << 24) | 0x800000 | ((-f) & 0x7FFFFF)


@njit(_W1, **_JIT)
def to_ieee32_bits_k(w):
    """C3x single word -> IEEE-754 single bits.

    TI Table 5-2 [TI §5.4].
    """
    w &= _M32
    e = ((w >> 24) ^ 0x80) - 0x80
    f = w & 0x7FFFFF
    if e <= -127:
        return 0                         # zero and the 2**-127 binade -> +0
    if not (w & 0x800000):
        return ((e + 127) << 23) | f
    if f == 0:
        if e == 127:
            return 0xFF800000            # -2**128 -> -inf
        return 0x80000000 | ((e + 128) << 23)
    return 0x80000000 | ((e + 127) << 23) | ((-f) & 0x7FFFFF)


# ---------------------------------------------------------------------------------------------
# array kernels: one ufunc per op; flagged results packed as st << 40 | value40

_I1 = ["int64(int64)"]
_I2 = ["int64(int64, int64)"]


@njit(**_JIT)
def _packed(r, st):
    """One int64 per ufunc element: ``st << 40 | reg40``."""
    return (st << 40) | (r & _M40)


@vectorize(_I1, cache=True)
def _ldf_v(w):
    return _packed(*ldf_st(w))


@vectorize(_I1, cache=True)
def _ldf_imm_v(u):
    return _packed(*ldf_imm_st(u))


@vectorize(_I1, cache=True)
def _stf_v(r):
    return stf_k(r)


@vectorize(_I2, cache=True)
def _addf_v(a, b):
    return _packed(*addf_st(a, b))


@vectorize(_I2, cache=True)
def _subf_v(a, b):
    return _packed(*subf_st(a, b))


@vectorize(_I2, cache=True)
def _mpyf_v(a, b):
    return _packed(*mpyf_st(a, b))


@vectorize(_I2, cache=True)
def _cmpf_v(a, b):
    return cmpf_st(a, b)


@vectorize(_I1, cache=True)
def _negf_v(a):
    return _packed(*negf_st(a))


@vectorize(_I1, cache=True)
def _absf_v(a):
    return _packed(*absf_st(a))


@vectorize(_I1, cache=True)
def _rnd_v(a):
    return _packed(*rnd_st(a))


@vectorize(_I1, cache=True)
def _norm_v(a):
    return _packed(*norm_st(a))


@vectorize(_I1, cache=True)
def _fix_v(a):
    return _packed(*fix_st(a))


@vectorize(_I1, cache=True)
def _float_v(i):
    return _packed(*float_st(i))


@vectorize(["int64(float64, int64)"], cache=True)
def _encode_v(x, mode):
    return encode_k(x, mode)


@vectorize(["float64(int64)"], cache=True)
def _decode_v(w):
    return decode_k(w)


@vectorize(["float64(int64)"], cache=True)
def _decode_reg_v(r):
    return decode_reg_k(r)


@vectorize(_I1, cache=True)
def _from_ieee_v(u):
    return from_ieee32_bits_k(u)


@vectorize(_I1, cache=True)
def _to_ieee_v(w):
    return to_ieee32_bits_k(w)


# ---------------------------------------------------------------------------------------------
# dispatch: Python ints -> scalar kernel, ndarrays -> ufunc

_I64_MIN, _I64_END = -(1 << 63), 1 << 63


def _int(x):
    """A scalar as an int64-range Python int holding its low 64 bits."""
    if type(x) is int and _I64_MIN <= x < _I64_END:
        return x
    x = int(x) & 0xFFFF_FFFF_FFFF_FFFF
    return x - (1 << 64) if x >> 63 else x


def _arr(x):
    """An integer array of any dtype as int64 (low 64 bits kept)."""
    x = np.asarray(x)
    if x.dtype.kind not in "iub":
        raise TypeError(f"c3x: expected an integer array, got dtype {x.dtype}")
    return x.astype(np.int64, copy=False)


def _split(p, with_flags):
    """Unpack ufunc results ``st << 40 | reg40``."""
    p = np.asarray(p)
    r = p & _M40
    return (r, p >> 40) if with_flags else r


def _flagged1(kernel, ufunc, with_flags, a):
    """Run a one-operand (reg, st) op on a scalar or an array."""
    if isinstance(a, np.ndarray):
        return _split(ufunc(_arr(a)), with_flags)
    r, st = kernel(_int(a))
    return (r, st) if with_flags else r


def _flagged2(kernel, ufunc, with_flags, a, b):
    """Run a two-operand (reg, st) op on scalars or arrays (broadcast)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return _split(ufunc(_arr(a), _arr(b)), with_flags)
    r, st = kernel(_int(a), _int(b))
    return (r, st) if with_flags else r


def _plain(kernel, ufunc, x):
    """Run a one-value op on a scalar or an array."""
    if isinstance(x, np.ndarray):
        return np.asarray(ufunc(_arr(x)))
    return kernel(_int(x))


# ---------------------------------------------------------------------------------------------
# public functions
#
# Parameters common to all of them: register operands (``a``, ``b``, ``reg``) are register
# images, word operands memory words, each a Python int or a numpy integer array (any integer
# dtype; arrays broadcast).  ``with_flags=True`` adds the status bits (ST started from 0).
# Scalars give Python ints, arrays give int64 arrays (see the module docstring).


def ldf(word, *, with_flags=False):
    """LDF mem -> R: exact, the raw bits are kept [TI §5.3].

    Parameters
    ----------
    word : int or ndarray
        Memory word(s).
    with_flags : bool
        Also return the status bits (N, Z; V = UF = 0).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(ldf_st, _ldf_v, with_flags, word)


def ldf_imm(u16, *, with_flags=False):
    """LDF #imm: short-immediate float -> register image.

    The exponent e = -8 is zero whatever the fraction bits (T6) [TI §5.3].

    Parameters
    ----------
    u16 : int or ndarray
        16-bit immediate field(s) ``e[15:12] s[11] f[10:0]``.
    with_flags : bool
        Also return the status bits (N, Z).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(ldf_imm_st, _ldf_imm_v, with_flags, u16)


def stf(reg):
    """STF R -> mem, truncating.

    The 8 mantissa LSBs are dropped (floor) [TI §5.3].

    Parameters
    ----------
    reg : int or ndarray
        Register image(s).

    Returns
    -------
    word : int or int64 ndarray
        Memory word(s), in ``[0, 2**32)``.
    """
    return _plain(stf_k, _stf_v, reg)


def addf(a, b, *, with_flags=False):
    """ADDF3 a + b on register images.

    Floor alignment, no guard bits, normalize [TI §5.6].

    Parameters
    ----------
    a, b : int or ndarray
        Register images.
    with_flags : bool
        Also return the status bits (N, Z, V, UF, LV, LUF).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged2(addf_st, _addf_v, with_flags, a, b)


def subf(a, b, *, with_flags=False):
    """SUBF3 a - b: align by floor, then subtract (U3) [TI §5.6].

    Parameters
    ----------
    a, b : int or ndarray
        Register images (minuend, subtrahend).
    with_flags : bool
        Also return the status bits (N, Z, V, UF, LV, LUF).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged2(subf_st, _subf_v, with_flags, a, b)


def mpyf(a, b, *, with_flags=False):
    """MPYF3 a * b on register images.

    24x24-bit product of truncated mantissas [TI §5.5].

    Parameters
    ----------
    a, b : int or ndarray
        Register images.
    with_flags : bool
        Also return the status bits (N, Z, V, UF, LV, LUF).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged2(mpyf_st, _mpyf_v, with_flags, a, b)


def negf(a, *, with_flags=False):
    """NEGF -a, exact then renormalized (T3, T4) [TI ch. 13 NEGF].

    Parameters
    ----------
    a : int or ndarray
        Register image(s).
    with_flags : bool
        Also return the status bits (N, Z, V, UF, LV, LUF).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(negf_st, _negf_v, with_flags, a)


def absf(a, *, with_flags=False):
    """ABSF |a|; |-2**128| saturates with V [TI ch. 13 ABSF].

    Parameters
    ----------
    a : int or ndarray
        Register image(s).
    with_flags : bool
        Also return the status bits (Z, V, LV).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(absf_st, _absf_v, with_flags, a)


def rnd(a, *, with_flags=False):
    """RND: round to single precision.

    Nearest, ties toward +inf (X1) [TI §5.8, 13-202].

    Parameters
    ----------
    a : int or ndarray
        Register image(s).
    with_flags : bool
        Also return the status bits (N, V, UF, LV, LUF; Z is never written).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(rnd_st, _rnd_v, with_flags, a)


def norm(a, *, with_flags=False):
    """NORM: normalize an unnormalized mantissa.

    No implied bit is assumed (T5) [TI §5.7, 13-182].

    Parameters
    ----------
    a : int or ndarray
        Register image(s) whose 32 mantissa bits are a plain two's-complement number.
    with_flags : bool
        Also return the status bits (N, Z, UF, LUF).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(norm_st, _norm_v, with_flags, a)


def cmpf(a, b):
    """CMPF: the status bits of SUBF3 a - b [TI §5.6, ch. 13 CMPF].

    Parameters
    ----------
    a, b : int or ndarray
        Register images.

    Returns
    -------
    st : int or int64 ndarray
    """
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.asarray(_cmpf_v(_arr(a), _arr(b)))
    return cmpf_st(_int(a), _int(b))


def fix(reg, *, with_flags=False):
    """FIX: floor to a signed 32-bit int, saturating.

    Exponents above 30 saturate to 0x7FFFFFFF / -2**31 [TI §5.9, 13-99].

    Parameters
    ----------
    reg : int or ndarray
        Register image(s).
    with_flags : bool
        Also return the status bits (N, Z, V, LV; UF = 0).

    Returns
    -------
    i or (i, st)
        Signed integer(s); the destination's exponent bits are not modelled.
    """
    if isinstance(reg, np.ndarray):
        p = np.asarray(_fix_v(_arr(reg)))
        i = ((p & _M32) ^ 0x80000000) - 0x80000000
        return (i, p >> 40) if with_flags else i
    i, st = fix_st(_int(reg))
    return (i, st) if with_flags else i


def float_(i, *, with_flags=False):
    """FLOAT: int32 -> register image, exact.

    Reads the low 32 bits as two's complement; 0 -> ZERO [TI ch. 13 FLOAT].

    Parameters
    ----------
    i : int or ndarray
        Integer(s); the low 32 bits are read as two's complement.
    with_flags : bool
        Also return the status bits (N, Z).

    Returns
    -------
    reg or (reg, st)
    """
    return _flagged1(float_st, _float_v, with_flags, i)


def encode(x, mode="rnd"):
    """Nearest single word to a float.

    Saturates above the range, flushes below [TI §5.3, 13-202].

    Parameters
    ----------
    x : float or ndarray
        Value(s); NaN raises ValueError.
    mode : {'rnd', 'away', 'rne', 'trunc'}
        Tie rule (ENCODE_MODES): TI RND (ties to +inf), GNU as (away from zero), GCC c4x (to
        even), MAME (magnitude truncated).

    Returns
    -------
    word : int or int64 ndarray
    """
    if mode not in ENCODE_MODES:
        raise ValueError(f"c3x.encode: mode must be one of {sorted(ENCODE_MODES)}, got {mode!r}")
    code = ENCODE_MODES[mode]
    if isinstance(x, np.ndarray):
        x = x.astype(np.float64, copy=False)
        if np.isnan(x).any():
            raise ValueError("c3x.encode: NaN has no C3x representation")
        return np.asarray(_encode_v(x, code))
    x = float(x)
    if x != x:
        raise ValueError("c3x.encode: NaN has no C3x representation")
    return encode_k(x, code)


def decode(word):
    """Exact value of a memory word [TI §5.3].

    Parameters
    ----------
    word : int or ndarray
        Memory word(s).

    Returns
    -------
    float or float64 ndarray
    """
    if isinstance(word, np.ndarray):
        return np.asarray(_decode_v(_arr(word)))
    return decode_k(_int(word))


def decode_reg(reg):
    """Exact value of a register image.

    32 significant bits always fit a double [TI §5.3].

    Parameters
    ----------
    reg : int or ndarray
        Register image(s).

    Returns
    -------
    float or float64 ndarray
    """
    if isinstance(reg, np.ndarray):
        return np.asarray(_decode_reg_v(_arr(reg)))
    return decode_reg_k(_int(reg))


def from_ieee32_bits(u32):
    """IEEE-754 single bits -> C3x single word.

    TI Table 5-1 [TI §5.4].

    Parameters
    ----------
    u32 : int or ndarray
        IEEE single bit pattern(s).

    Returns
    -------
    word : int or int64 ndarray
    """
    return _plain(from_ieee32_bits_k, _from_ieee_v, u32)


def to_ieee32_bits(word):
    """C3x single word -> IEEE-754 single bits.

    TI Table 5-2 [TI §5.4].

    Parameters
    ----------
    word : int or ndarray
        Memory word(s).

    Returns
    -------
    u32 : int or int64 ndarray
    """
    return _plain(to_ieee32_bits_k, _to_ieee_v, word)
