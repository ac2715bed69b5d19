"""Elementary routines (recip, rsqrt, sqrt, exp, log, asinh, sin, cos) per format against float64.

Unit u per format: ieee32 rounds to nearest, so one op costs <= 2**-24 relative (half an ulp of a
24-bit significand); c3x truncates, and MPYF first truncates both operands to 24-bit mantissas, so
one op costs < 2**-23 relative (a whole ulp, one-sided).  Bounds, in those units:

recip  the Newton-Raphson limit after 3 steps from a 1/17 seed is (1/17)**8 = 1.4e-10 < u, and
       the error of the last step y (2 - x y) passes through at first order: x*y (<= 2u on c3x:
       both operands truncated; 1u ieee32), the subtraction (<= 1u), the final multiply (<= 2u)
       -> 5u.
rsqrt  y (1.5 - h y**2): an error eta in h y**2 enters the result as eta/2 (h y**2 = 1/2); eta <=
       4u (h, y*y, the product), then the subtraction 1u and the final multiply 2u -> 5u; + 1u seed
       parity multiply slack -> 6u.
sqrt   a * rsqrt(a): + 2u -> 8u.
exp    the Cody-Waite reduction is exact but for the last subtraction (<= 1u absolute in r, so
       <= 1u relative in e**r) and the ulp of a itself (|a| u absolute); Horner over 10 positive
       coefficients on r >= 0 is within gamma_18 ~ 18u (Higham, Accuracy and Stability, eq. 5.3);
       the final 2**n multiply 2u -> (21 + |a|) u relative.
log    a = (1 + t) 2**e: t = m - 1 exact (Sterbenz); Horner of g(t) = ln(1 + t)/t over 12
       alternating coefficients: |error| <= gamma_22 max_t t sum |c_k| t**k = 22 * 2.79 u ~ 61u
       absolute (Higham eq. 5.3; 2.79 computed from LOG_COEFFS on [0, 1]), the product t*g 2u;
       e*HI exact, the two additions of e*ln2 2u relative to |ln a| -> (63 + 2|ln a|) u
       absolute.  (The interpolant's own error, 7e-11, is below both units.)
asinh  w = |a| + sqrt(a**2 + 1) to (2 + 1 + 8 + 1) u relative, which is 12u absolute in ln w;
       + log's bound at w -> (75 + 2|asinh a|) u absolute.
sin    reduction: k*HI exact, a - k*HI exact (Sterbenz), - k*LO and /2pi <= 3u in t -> 2pi*3u; the
cos    fold 0.5 - t is exact; t * P(t**2) with alternating coefficients of condition <= sinh(pi/2)
       / sin(pi/2) = 2.3, Horner 6 terms -> 2.3 * gamma_12 ~ 28u -> 47u absolute.
"""

import math

import numpy as np
import pytest

from dsp.formats import make_arith

UNIT = {"ieee32": 2.0**-24, "c3x": 2.0**-23}
N = 20_000


def _inputs(ar, x):
    """Quantize the float64 test points to the target's memory words, as the firmware sees them."""
    word = ar.encode(x)
    return ar.load(word), ar.decode(word)


def _run(ar, name, x):
    v, exact_in = _inputs(ar, x)
    got = np.asarray(ar.to_float(getattr(ar, name)(v)), dtype=np.float64)
    return got, exact_in


CASES = [
    ("recip", lambda rng: rng.choice([-1, 1], N) * np.exp(rng.uniform(-40, 40, N)),
     lambda x: 1 / x, "rel", lambda x: 5.0),
    ("rsqrt", lambda rng: np.exp(rng.uniform(-40, 40, N)), lambda x: 1 / np.sqrt(x), "rel",
     lambda x: 6.0),
    ("sqrt", lambda rng: np.exp(rng.uniform(-40, 40, N)), np.sqrt, "rel", lambda x: 8.0),
    ("exp", lambda rng: rng.uniform(-60, 60, N), np.exp, "rel", lambda x: 21.0 + np.abs(x)),
    ("log", lambda rng: np.exp(rng.uniform(-40, 40, N)), np.log, "abs",
     lambda x: 63.0 + 2.0 * np.abs(np.log(x))),
    ("asinh", lambda rng: rng.choice([-1, 1], N) * np.exp(rng.uniform(-20, 20, N)), np.arcsinh,
     "abs", lambda x: 75.0 + 2.0 * np.abs(np.arcsinh(x))),
    ("sin", lambda rng: rng.uniform(-200, 200, N), np.sin, "abs", lambda x: 47.0),
    ("cos", lambda rng: rng.uniform(-200, 200, N), np.cos, "abs", lambda x: 47.0),
]


@pytest.mark.parametrize("fmt", sorted(UNIT))
@pytest.mark.parametrize("name, draw, ref, kind, bound", CASES, ids=[c[0] for c in CASES])
def test_elementary_format_within_stated_bound(fmt, name, draw, ref, kind, bound):
    ar = make_arith(fmt)
    rng = np.random.default_rng(20261212)
    got, x = _run(ar, name, draw(rng))
    want = ref(x)
    err = np.abs(got - want) / (np.abs(want) if kind == "rel" else 1.0) / UNIT[fmt]
    worst = int(np.argmax(err / bound(x)))
    print(f"{fmt} {name}: max {err.max():.2f} u, rms {np.sqrt(np.mean(err**2)):.2f} u")
    assert np.all(err <= bound(x)), (
        f"{fmt} {name}({x[worst]!r}) = {got[worst]!r}, want {want[worst]!r}: "
        f"{err[worst]:.2f} u > bound {bound(x)[worst] if np.ndim(bound(x)) else bound(x)} u")


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_recip_zero_saturates_to_huge(fmt):
    ar = make_arith(fmt)
    assert ar.to_float(ar.recip(ar.const(0.0))) == pytest.approx(ar.huge, rel=2.0**-22)


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_sqrt_zero_is_zero(fmt):
    ar = make_arith(fmt)
    assert ar.to_float(ar.sqrt(ar.const(0.0))) == 0.0


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_elementary_scalar_and_batch_paths_agree(fmt):
    x = np.array([0.3, -2.5, 17.0, 1e-3, 5e4])
    batch, scalar = make_arith(fmt), make_arith(fmt)
    for name in ("recip", "sin", "cos", "exp"):
        arr = batch.to_float(getattr(batch, name)(batch.load(batch.encode(x))))
        one = [scalar.to_float(getattr(scalar, name)(scalar.load(scalar.encode(float(v)))))
               for v in x]
        np.testing.assert_array_equal(np.asarray(arr, dtype=np.float64),
                                      np.asarray(one, dtype=np.float64))


@pytest.mark.parametrize("fmt", sorted(UNIT))
def test_recip_counts_are_per_stream_and_data_independent(fmt):
    small, big = make_arith(fmt), make_arith(fmt)
    small.recip(small.load(small.encode(3.0)))
    big.recip(big.load(big.encode(np.linspace(1.0, 9.0, 64))))
    assert small.counts == big.counts
    assert small.counts["MPYF"] == 1 + 1 + 2 * 3   # seed slope, 2**-e, 2 per Newton-Raphson step


def test_float64_elementary_is_numpy_reference():
    ar = make_arith("float64")
    x = np.linspace(0.1, 10.0, 101)
    np.testing.assert_array_equal(ar.sqrt(x), np.sqrt(x))
    np.testing.assert_array_equal(ar.sin(x), np.sin(x))
    assert ar.recip(4.0) == 0.25


def test_make_arith_unknown_format_names_choices():
    with pytest.raises(ValueError, match="unknown number format 'c4x'.*c3x"):
        make_arith("c4x")


def test_exp_overflow_is_counted_not_silent():
    ar = make_arith("ieee32")
    r = ar.exp(ar.const(200.0))
    assert not math.isfinite(float(r)) or float(r) >= ar.huge
    assert ar.events["overflow"] >= 1


# ---- fixed point: absolute error in LSBs of the working format --------------------------------
#
# Q8.24 (lsb = 2**-24, range [-128, 128)), HALF_UP rounding: every requantize costs <= 1/2 lsb.
# recip  the last Newton-Raphson step y (2 - a y): the 1/2-lsb error of a*y is multiplied by y,
#        the final product adds 1/2 lsb, the 2 - a*y subtraction is exact -> (1 + |y|) lsb;
#        a factor 2 for the second-to-last step's residual, which the last step only halves
#        near the range ends -> (1 + 2|y|) lsb.
# rsqrt  r = y (1.5 - q), q = h y**2, so dr = y dq (the NR map is flat at its fixed point, so
#        the incoming error of y drops out): dq = y**2 dh + h d(y*y) + 1/2 <= 1/(2a) + a/4 + 1/2
#        (h = a/2 and y*y each rounded by 1/2 lsb), and the final product adds 1/2 -> with
#        y = a**-1/2: (1 + y (1/(2a) + a/4 + 1)) lsb.
# sqrt   a * rsqrt(a): |a| times the rsqrt bound, + 1/2 lsb.
# exp    reduction (n*LO rounded) 1 lsb, Horner with 10 quantized coefficients <= 11 lsb, then the
#        2**n shift multiplies the error by 2**n (n > 0) -> (12 * 2**max(n, 0) + 1) lsb.
# sin    k*LO costs 1/2 lsb per turn, t = r/2pi costs (1/2 + pi/2) lsb in t, i.e. 2 pi x that in
#  cos   the sine; Horner in t**2 and the final *t stay below 8 lsb -> (24 + |a|/4) lsb.
LSB = 2.0**-24


def _rsqrt_lsb(a):
    return 1 + (1 / (2 * a) + a / 4 + 1) / np.sqrt(a)


def _fixed_bounds(name, x):
    if name == "recip":
        return 1 + 2 * np.abs(1 / x)
    if name == "rsqrt":
        return _rsqrt_lsb(x)
    if name == "sqrt":
        return 0.5 + x * _rsqrt_lsb(x)
    if name == "exp":
        return 12 * 2.0 ** np.maximum(np.floor(x / math.log(2)), 0) + 1
    return 24 + np.abs(x) / 4


FIXED_CASES = [
    ("recip",
     lambda rng: rng.choice([-1, 1], N) * np.exp(rng.uniform(math.log(0.05), math.log(100), N)),
     lambda x: 1 / x),
    ("rsqrt", lambda rng: np.exp(rng.uniform(math.log(0.01), math.log(100), N)),
     lambda x: 1 / np.sqrt(x)),
    ("sqrt", lambda rng: np.exp(rng.uniform(math.log(0.01), math.log(100), N)), np.sqrt),
    ("exp", lambda rng: rng.uniform(-5, 4.8, N), np.exp),
    ("sin", lambda rng: rng.uniform(-30, 30, N), np.sin),
    ("cos", lambda rng: rng.uniform(-30, 30, N), np.cos),
]


@pytest.mark.parametrize("name, draw, ref", FIXED_CASES, ids=[c[0] for c in FIXED_CASES])
def test_elementary_fixed_q8_24_within_stated_lsb_bound(name, draw, ref):
    ar = make_arith("q8.24")
    got, x = _run(ar, name, draw(np.random.default_rng(7)))
    err = np.abs(got - ref(x)) / LSB
    bound = _fixed_bounds(name, x)
    worst = int(np.argmax(err / bound))
    print(f"q8.24 {name}: max {err.max():.2f} lsb, rms {np.sqrt(np.mean(err**2)):.2f} lsb")
    assert np.all(err <= bound), (f"q8.24 {name}({x[worst]!r}): {err[worst]:.2f} lsb > "
                                  f"{bound[worst]:.2f}")
    assert ar.events["overflow"] == 0


def test_float64_log_and_asinh_are_numpys_and_priced_as_the_c3x_routine():
    """float64 is the reference: its log and asinh are numpy's to the bit (not the firmware's
    polynomial, which is 7e-11 off in float64), counted as one pseudo-op each, and the ledger
    prices each as the c3x routine's own instruction mix (firmware_model.accounting.ROUTINES)."""
    from firmware_model.accounting import expand, routine_mix
    x = np.array([1e-30, 1e-3, 0.5, 1.0, 3.0, 1e6])
    ar = make_arith("float64")
    np.testing.assert_array_equal(ar.to_float(ar.log(ar.const(x))), np.log(x))
    np.testing.assert_array_equal(ar.to_float(ar.asinh(ar.const(np.r_[-x, 0.0, x]))),
                                  np.arcsinh(np.r_[-x, 0.0, x]))
    assert (ar.counts["LOG"], ar.counts["ASINH"]) == (1, 1)
    assert not {"MPYF", "ADDF", "SUBF"} & set(+ar.counts)      # no polynomial ran
    for op, method, arg in (("LOG", "log", 1.5), ("ASINH", "asinh", -0.7)):
        c3 = make_arith("c3x")
        getattr(c3, method)(c3.load(c3.encode(arg)))
        c3.counts["LDF"] -= 1                         # the argument's load is the caller's
        assert routine_mix(op) == +c3.counts and expand({op: 2})["MPYF"] == 2 * c3.counts["MPYF"]


# ---- fixed point: the normalised sqrt and asinh (no intermediate beyond the result) ---------
#
# Q20.44 (lsb u = 2**-44, range [-2**19, 2**19)), the 64-bit working format of the per-variable
# designs.  sqrt(a), a = m 2**e (e even, m in [1, 4)): split_exp's right shift of a >= 1 rounds
# m by 1/2 u, which moves sqrt(m) by <= u/4; m rsqrt(m) is the Q8.24 derivation's sqrt at m
# (0.5 + m rsqrt_lsb(m) lsb); the 2**(e/2) shift multiplies that, and a right shift rounds by
# another 1/2 lsb -> ((0.75 + m rsqrt_lsb(m)) 2**(e/2) + 0.5) lsb.  1/sqrt(a) itself reaches
# 2**22 at a = 2**-44: a * rsqrt(a) saturated there (the planted fault below).
# asinh: its logs carry the degree-11 polynomial's own error E (computed here from the
# coefficients in float64 against numpy's log1p: no format involved) at most twice (the
# |a| >= 1 form adds two logs), and each log's Horner steps, the two-part e ln2 and the sums
# round by <= 16 lsb (12 coefficients, 3 products and sums, 1/2 lsb each, times the |t| <= 1
# gain), the sqrt adds <= 9 lsb / 2 at arguments in [1, 2] (the bound above): 2 E + 64 lsb.
Q20_44 = 2.0**-44


def _sqrt_q20_44_lsb(x):
    e = 2 * np.floor(np.log2(x) / 2)
    m = x / 2.0**e
    return (0.75 + m * _rsqrt_lsb(m)) * 2.0 ** (e / 2) + 0.5


@pytest.mark.parametrize("name", ["sqrt", "asinh"])
def test_fixed_normalised_routines_within_bound_and_never_saturate(name):
    from dsp.formats.elementary import LOG_COEFFS
    from dsp.formats.fixed import QFormat
    from dsp.formats.fixed_arith import FixedArith
    ar = FixedArith(QFormat(64, 44))
    rng = np.random.default_rng(11)
    if name == "sqrt":
        x = np.exp2(rng.uniform(-40, 18.9, N))
        bound = _sqrt_q20_44_lsb(x)
    else:
        x = rng.choice([-1, 1], N) * np.exp2(rng.uniform(-20, 18.9, N))
        t = np.linspace(0.0, 1.0, 200_001)
        poly = t * np.polynomial.polynomial.polyval(t, LOG_COEFFS)
        e_poly = float(np.max(np.abs(poly - np.log1p(t))))
        bound = np.full(N, 2 * e_poly / Q20_44 + 64)
    got, exact_in = _run(ar, name, x)
    err = np.abs(got - getattr(np, "arcsinh" if name == "asinh" else name)(exact_in)) / Q20_44
    worst = int(np.argmax(err / bound))
    print(f"q20.44 {name}: max {err.max():.1f} lsb, worst/bound {err[worst] / bound[worst]:.4f}")
    assert np.all(err <= bound), (f"{name}({exact_in[worst]!r}): {err[worst]:.1f} > "
                                  f"{bound[worst]:.1f}")
    assert ar.events["overflow"] == 0
