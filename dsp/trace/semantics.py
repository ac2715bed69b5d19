"""What each tape operation does, per number format: the rules both engines run.

The interpreter (dsp.trace.interp) calls these per opcode, the generated code (dsp.trace.codegen)
writes one call per operation; neither writes a rule of its own, so the two cannot drift.  c3x:
the ``dsp.formats.c3x`` kernels with their V and UF status bits counted; float64 and ieee32: the
IEEE operation at the format's precision (ieee32: both operands and the result in float32,
round to nearest-even), a non-finite result counted as overflow, as the counting path
(dsp.formats.ieee_arith) counts it -- the tests hold every engine to that path bit for bit.

The functions are numba-compiled when a tape first runs (:func:`jit`): importing this module
loads neither numba nor dsp.formats.c3x, so a command that runs no tape starts quickly.  The tape
cache (dsp.trace.codegen) keys generated code by this file's and dsp/formats/c3x.py's hash.
"""

from __future__ import annotations

import math
import threading

import numpy as np

__all__ = ["compiled_later", "jit", "flagged", "flagged_u", "sel", "split_c3x_u", "split_c3x",
           "scale2_c3x_u", "scale2_c3x", "c3x_arith", "ieee_arith", "fin", "pow2", "ieee_fix",
           "ieee_split", "f64_add", "f64_sub", "f64_mul", "f64_scale2", "f32_add", "f32_sub",
           "f32_mul", "f32_scale2", "f64_recip", "f64_rsqrt", "f64_sqrt", "f64_sin", "f64_cos"]

I32_MIN, I32_MAX = -(2 ** 31), 2 ** 31 - 1
_LAZY: list[tuple[dict, str, dict]] = []    # (module globals, function name, njit options)
_JIT_LOCK = threading.Lock()


def compiled_later(**options):
    """``numba.njit(**options)``, applied by :func:`jit` in the function's own module."""
    def mark(fn):
        _LAZY.append((fn.__globals__, fn.__name__, options))
        return fn
    return mark


def jit() -> None:
    """Bind every marked function to its compiled version, once per process (numba's disk
    cache: a load after the first run)."""
    global c3x
    with _JIT_LOCK:
        if not _LAZY:
            return
        from numba import njit

        from dsp.formats import c3x
        for space, name, options in _LAZY:
            space[name] = njit(**options)(space[name])
        _LAZY.clear()


_rule = compiled_later(cache=True, nogil=True)


# ---- c3x ------------------------------------------------------------------------------------
@_rule
def flagged(r_st, ev):
    """The result of a ``dsp.formats.c3x.*_st`` kernel; its V and UF status bits counted into ev."""
    r, st = r_st
    ev[0] += (st >> 1) & 1               # ST_V
    ev[1] += (st >> 4) & 1               # ST_UF
    return r


@_rule
def flagged_u(r_st, ev):
    """:func:`flagged` of a ``dsp.formats.c3x.*_u`` kernel's (M, e, st): (M, e)."""
    m, e, st = r_st
    ev[0] += (st >> 1) & 1               # ST_V
    ev[1] += (st >> 4) & 1               # ST_UF
    return m, e


@_rule
def sel(c, a, b):
    """a where c else b (LDFcond)."""
    return a if c != 0 else b


@_rule
def split_c3x_u(m, e):
    """C3xArith.split_exp on an unpacked register: (M, e) of the mantissa at exponent 0 and the
    exponent, from the stored single (PUSHF; POP; ASH; AND; PUSH; POPF): LDF(STF(a) & 0xFFFFFF)."""
    return c3x.stored_u(m), 0, e


@_rule
def split_c3x(a):
    """:func:`split_c3x_u` on a register image: (m, e)."""
    m, me, e = split_c3x_u(c3x._man(a), c3x._exp(a))
    return c3x._pack(m, me), e


@_rule
def scale2_c3x_u(am, ae, n, ev):
    """C3xArith.scale2 on an unpacked register: MPYF by the word n << 24 (M = 2**31 at
    exponent n), saturating n > 127, flushing n < -127."""
    be = -128 if n < -127 else min(max(n, -127), 127)
    m, e = flagged_u(c3x.mpyf_u(am, ae, 0x80000000, be), ev)
    if ae != -128:
        if n > 127:
            ev[0] += 1
            m, e = (c3x._SAT_NEG_M if am < 0 else c3x._SAT_POS_M), 127
        elif n < -127:
            ev[1] += 1
    return m, e


@_rule
def scale2_c3x(a, n, ev):
    """:func:`scale2_c3x_u` on a register image."""
    m, e = scale2_c3x_u(c3x._man(a), c3x._exp(a), n, ev)
    return c3x._pack(m, e)


@_rule
def c3x_arith(k, a, b):
    """ADDF (k 0), SUBF (1) or MPYF (2) of two register images: (result, status), the
    interpreter's one branch for the three."""
    if k == 0:
        return c3x.addf_st(a, b)
    if k == 1:
        return c3x.subf_st(a, b)
    return c3x.mpyf_st(a, b)


# ---- float64 and ieee32 ---------------------------------------------------------------------
@_rule
def fin(r, ev):
    """An IEEE result; a non-finite one counted as overflow (as ieee_arith's _finite)."""
    ev[0] += 1 - int(math.isfinite(r))
    return r


@_rule
def f64_add(x, y, ev):
    return fin(x + y, ev)


@_rule
def f64_sub(x, y, ev):
    return fin(x - y, ev)


@_rule
def f64_mul(x, y, ev):
    return fin(x * y, ev)


@_rule
def f64_scale2(x, n, ev):
    """_IeeeArith.scale2: x * 2**n (n clipped to the float64 range)."""
    return fin(x * pow2(n), ev)


@_rule
def f32_add(x, y, ev):
    return fin(np.float32(x) + np.float32(y), ev)


@_rule
def f32_sub(x, y, ev):
    return fin(np.float32(x) - np.float32(y), ev)


@_rule
def f32_mul(x, y, ev):
    return fin(np.float32(x) * np.float32(y), ev)


@_rule
def f32_scale2(x, n, ev):
    """Ieee32Arith.scale2: the float32 MPYF by 2**n."""
    return fin(np.float32(x) * np.float32(pow2(n)), ev)


@_rule
def ieee_arith(k, x, y, single, ev):
    """ADD (k 0), SUB (1) or MUL (2) in float64, or with ``single`` in ieee32 (its float32
    result as a float64): the interpreter's one branch for the three."""
    if single:
        if k == 0:
            return float(f32_add(x, y, ev))
        if k == 1:
            return float(f32_sub(x, y, ev))
        return float(f32_mul(x, y, ev))
    if k == 0:
        return f64_add(x, y, ev)
    if k == 1:
        return f64_sub(x, y, ev)
    return f64_mul(x, y, ev)


@_rule
def pow2(n):
    """2**n as _IeeeArith.scale2 builds it (n clipped to the float64 range)."""
    return math.ldexp(1.0, min(max(n, -1074), 1023))


@_rule
def ieee_fix(x, ev):
    """FIX of the IEEE formats: floor saturated to int32 (counted), NaN -> 0."""
    f = np.floor(x)
    ev[0] += int(f > I32_MAX or f < I32_MIN)
    if math.isnan(f):
        return 0
    return int(min(max(f, I32_MIN), I32_MAX))


@_rule
def ieee_split(x):
    """_IeeeArith.split_exp: (m, e), m = 2 frexp mantissa (exact in either precision)."""
    m, e = math.frexp(float(x))
    return m * 2.0, int(e) - 1


@_rule
def f64_recip(x, ev):
    return fin(1.0 / x, ev)


@_rule
def f64_rsqrt(x, ev):
    return fin(1.0 / np.sqrt(x), ev)


@_rule
def f64_sqrt(x, ev):
    return fin(np.sqrt(x), ev)


@_rule
def f64_sin(x, ev):
    return fin(np.sin(x), ev)


@_rule
def f64_cos(x, ev):
    return fin(np.cos(x), ev)
