"""Elementary routines as C3x firmware computes them, written once over the Arith interface.

The TMS320C3x has no divide, square-root or transcendental instruction; firmware builds them from
MPYF/ADDF/SUBF, FIX/FLOAT and integer operations on the float image (TI SPRU031 §11 style; cost
anchors in docs/reference/c3x.md §8).  Every routine here runs in whatever format ``ar`` is, so the
c3x result is the chip's, the ieee32 result an IEEE single core's, and so on.

Algorithms and their error budgets (documented in docs/arithmetic.md, tested per format):

recip   seed y0 = (24/17 - 8/17 m) 2**-e  for |a| = m 2**e, m in [1, 2)   (|1 - a y0| <= 1/17),
        then ``RECIP_ITERATIONS`` Newton-Raphson steps y <- y (2 - a y)   (error squares each step:
        (1/17)**8 = 1.4e-10 after 3).  recip(0) saturates to +``ar.huge``.
rsqrt   a = m 2**e with e made even (m in [1, 4)), linear minimax seed for m**-1/2, then
        ``RSQRT_ITERATIONS`` steps y <- y (1.5 - (a/2) y**2).   sqrt(a) = a * rsqrt(a), sqrt(0) = 0.
exp     n = floor(a log2 e), r = a - n ln2 (two-part ln2, Cody-Waite), e**r by a degree-9
        polynomial on [0, ln2]; result = 2**n * p(r) (exponent built by integer ops).
log     a = m 2**e, m in [1, 2): ln a = e ln2 + t g(t), t = m - 1, g(t) = ln(1 + t) / t by a
        degree-11 polynomial on [0, 1] (Chebyshev nodes); log(0) = -huge.
asinh   sign(a) ln(|a| + sqrt(a**2 + 1)); asinh(0) = 0 (the input layer of SONFIN's baseline
        scaling, docs/sonfin.md).

Fixed point, where a register has no exponent, uses two routines that form no intermediate
larger than their result (docs/arithmetic-fixed.md §11): ``sqrt_normalised`` takes the square
root of the mantissa, sqrt(m 2**e) = m rsqrt(m) 2**(e/2) (1/sqrt(a) of a small a does not fit
the format), and ``asinh_normalised`` uses ln|a| + ln(1 + sqrt(1 + (1/a)**2)) for |a| >= 1
(a**2 does not fit when |a| is above the format's square root).
sin/cos k = nearest whole turn, r = a - k 2pi (two-part 2pi), t = r / 2pi in [-1/2, 1/2), folded
        to [-1/4, 1/4] by symmetry, then sin(2 pi t) by an odd degree-11 polynomial; cos uses
        t + 1/4.

Polynomial coefficients are Chebyshev-node interpolants computed here in float64 and quantized to
the target format on load (``ar.const``), as an assembler would from a coefficient table.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "recip", "rsqrt", "sqrt", "exp", "log", "asinh", "sin", "cos", "sqrt_normalised",
    "asinh_normalised",
    "RECIP_ITERATIONS", "RSQRT_ITERATIONS", "EXP_COEFFS", "LOG_COEFFS", "SIN_COEFFS",
    "RSQRT_SEED",
]

RECIP_ITERATIONS = 3
RSQRT_ITERATIONS = 4


def _chebyshev_fit(fn, lo: float, hi: float, deg: int) -> np.ndarray:
    """Monomial coefficients (lowest first) of the Chebyshev-node interpolant of fn on [lo, hi]."""
    k = np.arange(deg + 1)
    nodes = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos(np.pi * (k + 0.5) / (deg + 1))
    cheb = np.polynomial.Chebyshev.fit(nodes, fn(nodes), deg, domain=[lo, hi])
    return cheb.convert(kind=np.polynomial.Polynomial).coef


def _odd_sin_coeffs(deg: int) -> np.ndarray:
    """Coefficients c1, c3, ... of sin(2 pi t) ~ sum c_k t**k on [-1/4, 1/4] (odd in t)."""
    # Fit g(u) = sin(2 pi sqrt(u)) / sqrt(u) in u = t**2 on [0, 1/16]; sin = t * g(t**2).
    def g(u):
        r = np.sqrt(u)
        return np.where(r > 0, np.sin(2 * np.pi * r) / np.where(r > 0, r, 1.0), 2 * np.pi)
    return _chebyshev_fit(g, 0.0, 1.0 / 16.0, (deg - 1) // 2)


def _rsqrt_seed() -> tuple[float, float]:
    """Minimax line c0 + c1 m for m**-1/2 on [1, 4] in relative error.

    g(m) = sqrt(m) (c0 + c1 m) must equioscillate: g(1) = g(4) = 1 - d and, at its maximum
    m* = -c0 / (3 c1), g(m*) = 1 + d.  g(1) = g(4) gives c0 = -7 c1, so m* = 7/3 and with
    c1 = -k: 6k = 1 - d, (14/3) sqrt(7/3) k = 1 + d, i.e. k = 2 / (6 + (14/3) sqrt(7/3)),
    d = 1 - 6k = 0.0860.
    """
    k = 2.0 / (6.0 + 14.0 / 3.0 * math.sqrt(7.0 / 3.0))
    return 7.0 * k, -k


# e**r on [0, ln 2], widened by 1/64 each side for the rounding of n = floor(a log2 e).
EXP_COEFFS = _chebyshev_fit(np.exp, -1.0 / 64.0, math.log(2.0) + 1.0 / 64.0, 9)
# ln(1 + t) = t g(t), g(t) = ln(1 + t) / t on [0, 1] (exact at t = 0: relative accuracy there).
LOG_COEFFS = _chebyshev_fit(lambda t: np.where(t > 0, np.log1p(t) / np.where(t > 0, t, 1.0), 1.0),
                            0.0, 1.0, 11)
SIN_COEFFS = _odd_sin_coeffs(11)
RSQRT_SEED = _rsqrt_seed()
_LOG2E = 1.0 / math.log(2.0)
_INV_2PI = 1.0 / (2.0 * math.pi)
# Two-part constants: the HI part has 8 significant bits, so n * HI is exact in any format with
# >= 24-bit mantissas for |n| < 2**16; LO carries the rest.
_LN2_HI = 177.0 / 256.0
_LN2_LO = math.log(2.0) - _LN2_HI
_TWO_PI_HI = 201.0 / 32.0
_TWO_PI_LO = 2.0 * math.pi - _TWO_PI_HI


def _horner(ar, coeffs, x):
    """sum coeffs[k] x**k by Horner: one MPYF and one ADDF per coefficient after the first."""
    p = ar.const(coeffs[-1])
    for c in coeffs[-2::-1]:
        p = ar.add(ar.mul(p, x), ar.const(c))
    return p


def recip(ar, a):
    """1/a (eq. (9)'s division in the RLS gain, done without a divide instruction)."""
    neg = ar.lt(a, ar.const(0.0))
    x = ar.abs(a)
    m, e = ar.split_exp(x)
    y = ar.sub(ar.const(24.0 / 17.0), ar.mul(ar.const(8.0 / 17.0), m))
    y = ar.scale2(y, ar.ineg(e))
    two = ar.const(2.0)
    for _ in range(RECIP_ITERATIONS):
        y = ar.mul(y, ar.sub(two, ar.mul(x, y)))
    y = ar.where(ar.is_zero(a), ar.const(ar.huge), y)
    return ar.where(neg, ar.neg(y), y)


def rsqrt(ar, a):
    """1/sqrt(a) for a > 0; rsqrt(0) saturates to +huge; a < 0 is outside the domain."""
    m, e = ar.split_exp(a)
    odd = ar.iand(e, 1)
    m = ar.where(odd, ar.mul(m, ar.const(2.0)), m)
    half_e = ar.ash(ar.isub(e, odd), -1)              # (e - odd) / 2, exact: e - odd is even
    c0, c1 = RSQRT_SEED
    y = ar.scale2(ar.add(ar.const(c0), ar.mul(ar.const(c1), m)), ar.ineg(half_e))
    h = ar.mul(a, ar.const(0.5))
    three_halves = ar.const(1.5)
    for _ in range(RSQRT_ITERATIONS):
        y = ar.mul(y, ar.sub(three_halves, ar.mul(h, ar.mul(y, y))))
    return ar.where(ar.is_zero(a), ar.const(ar.huge), y)


def sqrt(ar, a):
    """sqrt(a) = a * rsqrt(a) for a >= 0 (exactly 0 at 0)."""
    return ar.where(ar.is_zero(a), ar.const(0.0), ar.mul(a, rsqrt(ar, a)))


def sqrt_normalised(ar, a):
    """sqrt(a) for a >= 0 from the mantissa: a = m 2**e with e even (m in [1, 4)), sqrt(m) =
    m rsqrt(m) in [1, 2), then scaled by 2**(e/2); exactly 0 at 0 (the mantissa of 0 is taken
    as 1, so rsqrt never sees 0)."""
    zero = ar.is_zero(a)
    m, e = ar.split_exp(a)
    odd = ar.iand(e, 1)
    m = ar.where(odd, ar.mul(m, ar.const(2.0)), m)
    m = ar.where(zero, ar.const(1.0), m)
    half_e = ar.ash(ar.isub(e, odd), -1)
    s = ar.scale2(ar.mul(m, rsqrt(ar, m)), half_e)
    return ar.where(zero, ar.const(0.0), s)


def asinh_normalised(ar, a):
    """asinh(a) = sign(a) (ln|a| + ln(1 + sqrt(1 + (1/a)**2))) for |a| >= 1, the
    :func:`asinh` form below 1 (both computed, one kept: data-independent control flow; the
    large-argument form of |a| < 1 is taken at 1)."""
    x = ar.abs(a)
    big = ar.lt(ar.const(1.0), x)
    xb = ar.where(big, x, ar.const(1.0))
    r = recip(ar, xb)
    large = ar.add(log(ar, xb), log(ar, ar.add(ar.const(1.0),
                                              sqrt_normalised(ar, ar.mac(ar.const(1.0), r, r)))))
    small = log(ar, ar.add(x, sqrt_normalised(ar, ar.mac(ar.const(1.0), x,
                                                          ar.where(big, ar.const(0.0), x)))))
    y = ar.where(big, large, small)
    return ar.where(ar.lt(a, ar.const(0.0)), ar.neg(y), y)


def exp(ar, a):
    """e**a = 2**n e**r, n = floor(a log2 e), r = a - n ln2 by a two-part (Cody-Waite) ln2."""
    n = ar.fix(ar.mul(a, ar.const(_LOG2E)))
    fn = ar.float_(n)
    r = ar.sub(ar.sub(a, ar.mul(fn, ar.const(_LN2_HI))), ar.mul(fn, ar.const(_LN2_LO)))
    return ar.scale2(_horner(ar, EXP_COEFFS, r), n)


def log(ar, a):
    """ln(a) for a > 0: e ln2 + ln(1 + t), a = (1 + t) 2**e; log(0) = -huge (a < 0 is outside
    the domain)."""
    m, e = ar.split_exp(a)
    fe = ar.float_(e)
    t = ar.sub(m, ar.const(1.0))
    p = ar.mul(t, _horner(ar, LOG_COEFFS, t))
    y = ar.add(ar.add(ar.mul(fe, ar.const(_LN2_HI)), p), ar.mul(fe, ar.const(_LN2_LO)))
    return ar.where(ar.is_zero(a), ar.neg(ar.const(ar.huge)), y)


def asinh(ar, a):
    """asinh(a) = sign(a) ln(|a| + sqrt(a**2 + 1)), odd by construction (|a| in, sign after)."""
    x = ar.abs(a)
    y = log(ar, ar.add(x, sqrt(ar, ar.mac(ar.const(1.0), x, x))))
    return ar.where(ar.lt(a, ar.const(0.0)), ar.neg(y), y)


def _turns(ar, a):
    """a / 2pi reduced to [-1/2, 1/2): k = nearest turn, r = a - k 2pi with a two-part 2pi."""
    k = ar.fix(ar.add(ar.mul(a, ar.const(_INV_2PI)), ar.const(0.5)))
    fk = ar.float_(k)
    r = ar.sub(ar.sub(a, ar.mul(fk, ar.const(_TWO_PI_HI))), ar.mul(fk, ar.const(_TWO_PI_LO)))
    return ar.mul(r, ar.const(_INV_2PI))


def _sin_folded(ar, t):
    """sin(2 pi t) for t in [-1/2, 1/2]: fold to [-1/4, 1/4] by symmetry, odd polynomial."""
    half, quarter = ar.const(0.5), ar.const(0.25)
    t = ar.where(ar.gt(t, quarter), ar.sub(half, t), t)
    t = ar.where(ar.lt(t, ar.neg(quarter)), ar.sub(ar.neg(half), t), t)
    return ar.mul(t, _horner(ar, SIN_COEFFS, ar.mul(t, t)))


def sin(ar, a):
    """sin(a), a in radians."""
    return _sin_folded(ar, _turns(ar, a))


def cos(ar, a):
    """cos(a) = sin(2 pi (t + 1/4)), t the reduced turn, wrapped back into [-1/2, 1/2]."""
    t = ar.add(_turns(ar, a), ar.const(0.25))
    return _sin_folded(ar, ar.where(ar.gt(t, ar.const(0.5)), ar.sub(t, ar.const(1.0)), t))
