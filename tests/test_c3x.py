"""Tests of dsp.formats.c3x against docs/arithmetic-c3x.md (TI SPRU031 §5.3-§5.9).

The oracle in this file is independent of the module: it reads register images and words with
the §2 value formula ``(1 + f) * 2**e`` / ``(-2 + f) * 2**e`` into exact ``Fraction`` values,
and models every §3 operation on those values (align by floor, exact sum or product, floor to 32
significant bits, saturate/flush).  Results are compared bit for bit, flags included.
"""

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dsp.formats import c3x
from dsp.formats.c3x import (
    SAT_NEG,
    SAT_POS,
    SAT_POS_SINGLE,
    ST_LUF,
    ST_LV,
    ST_N,
    ST_UF,
    ST_V,
    ST_Z,
    WORD_MAX,
    WORD_MIN,
    WORD_ZERO,
    ZERO,
)

# local to this file (no global profile): sized to keep the file well under a minute
PROP = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
PROP_CORE = settings(PROP, max_examples=1000)   # the ADDF/SUBF/MPYF oracle comparisons

M32 = 0xFFFFFFFF
OVF = ST_V | ST_LV
UNF = ST_Z | ST_UF | ST_LUF
TWO = Fraction(2)


# ---------------------------------------------------------------------------------------------
# independent exact oracle (§2 value formula, §3 operations on exact values)


def sexp(img, shift):
    e = (img >> shift) & 0xFF
    return e - 256 if e >= 128 else e


def value_reg(r):
    """Exact value of a 40-bit image: (1 + f) 2**e or (-2 + f) 2**e, f = man[30:0] / 2**31."""
    e = sexp(r, 32)
    if e == -128:
        return Fraction(0)
    lead = -2 if (r >> 31) & 1 else 1
    return (lead + Fraction(r & 0x7FFFFFFF, 2**31)) * TWO**e


def value_word(w):
    """Exact value of a 32-bit word, same formula with a 23-bit fraction."""
    e = sexp(w, 24)
    if e == -128:
        return Fraction(0)
    lead = -2 if (w >> 23) & 1 else 1
    return (lead + Fraction(w & 0x7FFFFF, 2**23)) * TWO**e


def binade(v):
    """e with v in [2**e, 2**(e+1)) for v > 0, or in [-2**(e+1), -2**e) for v < 0."""
    a = abs(v)
    e = a.numerator.bit_length() - a.denominator.bit_length()
    if v > 0:
        while TWO**e > a:
            e -= 1
        while TWO**(e + 1) <= a:
            e += 1
    else:
        while TWO**e >= a:
            e -= 1
        while TWO**(e + 1) < a:
            e += 1
    return e


def pack(v, fbits, eshift):
    """Bits of an exactly representable nonzero value with an fbits fraction field."""
    e = binade(v)
    t = v / TWO**e                       # in [1, 2) or [-2, -1)
    neg = t < 0
    f = (t + 2 if neg else t - 1) * 2**fbits
    assert f.denominator == 1 and 0 <= f < 2**fbits
    return ((e & 0xFF) << eshift) | (int(neg) << fbits) | int(f)


def reg_of(v):
    return ZERO if v == 0 else pack(v, 31, 32)


def word_of(v):
    return WORD_ZERO if v == 0 else pack(v, 23, 24)


def finish(s):
    """Exact nonzero value -> floor to 32 significant bits, saturate / flush: (reg, st)."""
    e = binade(s)
    if e > 127:
        return (SAT_NEG, OVF | ST_N) if s < 0 else (SAT_POS, OVF)
    if e < -127:
        return ZERO, UNF
    q = TWO**(e - 31)
    r = math.floor(s / q) * q
    return reg_of(r), (ST_N if r < 0 else 0)


def o_copy(r):
    v = value_reg(r)
    if v == 0:
        return ZERO, ST_Z
    return r, (ST_N if v < 0 else 0)


def o_negf(a):
    v = value_reg(a)
    return (ZERO, ST_Z) if v == 0 else finish(-v)


def o_absf(a):
    v = value_reg(a)
    return (ZERO, ST_Z) if v == 0 else finish(abs(v))


def o_addsub(a, b, sign):
    """ADDF (sign = +1) / SUBF (sign = -1): align both at the larger exponent by floor."""
    va, vb = value_reg(a), value_reg(b)
    if vb == 0:
        return o_copy(a)
    if va == 0:
        return o_copy(b) if sign > 0 else o_negf(b)
    ea, eb = sexp(a, 32), sexp(b, 32)
    if abs(ea - eb) >= 32:               # U1
        if ea > eb:
            return o_copy(a)
        return o_copy(b) if sign > 0 else o_negf(b)
    q = TWO**(max(ea, eb) - 31)
    s = math.floor(va / q) * q + sign * (math.floor(vb / q) * q)
    return (ZERO, ST_Z) if s == 0 else finish(s)


def trunc24(r):
    """A register value truncated (floor) to a 24-bit single mantissa."""
    q = TWO**(sexp(r, 32) - 23)
    return math.floor(value_reg(r) / q) * q


def o_mpyf(a, b):
    if value_reg(a) == 0 or value_reg(b) == 0:
        return ZERO, ST_Z
    return finish(trunc24(a) * trunc24(b))


def o_rnd(a):
    v = value_reg(a)
    if v == 0:
        return ZERO, ST_UF | ST_LUF
    q = TWO**(sexp(a, 32) - 23)
    r, s = finish(math.floor(v / q + Fraction(1, 2)) * q)
    if s & ST_V:
        r = SAT_POS_SINGLE
    return r, s & ~ST_Z


def o_norm(a):
    m = a & M32
    m = m - 2**32 if m >> 31 else m
    if m == 0:
        return ZERO, ST_Z
    r, s = finish(m * TWO**(sexp(a, 32) - 31))
    return r, s & ~ST_Z


def o_fix(a):
    v = value_reg(a)
    i = math.floor(v)
    if i > 2**31 - 1:
        return 2**31 - 1, OVF
    if i < -2**31:
        return -2**31, OVF | ST_N
    return i, (ST_N if i < 0 else ST_Z if i == 0 else 0)


def o_float(i):
    i = (i & M32) - (2**32 if i & 0x80000000 else 0)
    return (ZERO, ST_Z) if i == 0 else finish(Fraction(i))


def o_encode(x, mode):
    v = Fraction(x)
    if v == 0:
        return WORD_ZERO
    q = TWO**(binade(v) - 23)
    t = v / q
    rounders = {
        "rnd": lambda t: math.floor(t + Fraction(1, 2)),
        "away": lambda t: int(math.copysign(math.floor(abs(t) + Fraction(1, 2)), t)),
        "rne": round,
        "trunc": math.trunc,
    }
    r = rounders[mode](t) * q
    e = binade(r)
    if e > 127:
        return WORD_MIN if r < 0 else WORD_MAX
    if e < -127:
        return WORD_ZERO
    return word_of(r)


# ---------------------------------------------------------------------------------------------
# operand strategies

EXP_EDGE = [-127, -126, -97, -96, -1, 0, 1, 30, 31, 32, 126, 127]
MAN_EDGE = [0, 1, 0x7F, 0x80, 0x7FFFFF80, 0x7FFFFFFF, 0x80000000, 0x80000001, 0xFFFFFF7F,
            0xFFFFFF80, 0xFFFFFFFF]
exps = st.one_of(st.integers(-127, 127), st.sampled_from(EXP_EDGE))
mans = st.one_of(st.integers(0, M32), st.sampled_from(MAN_EDGE))
regs = st.builds(lambda e, m: ((e & 0xFF) << 32) | m, exps, mans)
zeros = st.sampled_from([ZERO, 0x80_12345678, 0x80_80000000, 0x80_FFFFFFFF])
operands = st.one_of(regs, regs, regs, zeros)
words = st.integers(0, M32)
normal_words = words.filter(lambda w: w >> 24 != 0x80)
modes = st.sampled_from(sorted(c3x.ENCODE_MODES))


def clamp_exp(e):
    return max(-127, min(127, e))


@st.composite
def pairs(draw):
    """Operand pairs: independent, close exponents, or near cancellation for ADDF and SUBF."""
    a = draw(regs)
    kind = draw(st.sampled_from(["any", "near", "cancel_sub", "cancel_add"]))
    if kind == "any":
        return a, draw(operands)
    if kind == "near":
        e = clamp_exp(sexp(a, 32) + draw(st.integers(-34, 34)))
        return a, ((e & 0xFF) << 32) | draw(mans)
    base = a if kind == "cancel_sub" else c3x.negf(a)
    return a, base ^ draw(st.integers(0, 2**draw(st.integers(0, 31)) - 1))


def reg(x):
    """Register image of an exactly representable float (test helper via the oracle)."""
    return reg_of(Fraction(x))


# ---------------------------------------------------------------------------------------------
# §2 worked examples and range ends

EXAMPLES = [(1.0, 0x00000000), (-1.0, 0xFF800000), (2.0, 0x01000000), (-2.0, 0x00800000),
            (0.5, 0xFF000000), (1.5, 0x00400000), (-1.5, 0x00C00000), (6.0, 0x02400000)]


@pytest.mark.parametrize("x, word", EXAMPLES)
def test_encode_single_worked_example_gives_ti_word(x, word):
    assert c3x.encode(x) == word


@pytest.mark.parametrize("x, word", EXAMPLES)
def test_decode_single_worked_example_gives_exact_value(x, word):
    assert c3x.decode(word) == x


def test_encode_rnd_one_tenth_gives_fc4ccccd():
    assert c3x.encode(0.1) == 0xFC4CCCCD


def test_encode_rnd_pi_gives_01490fdb():
    assert c3x.encode(math.pi) == 0x01490FDB


@pytest.mark.parametrize("word, value", [
    (WORD_MAX, (2 - TWO**-23) * TWO**127),
    (0x81000000, TWO**-127),
    (0x81FFFFFF, (-1 - TWO**-23) * TWO**-127),
    (WORD_MIN, -TWO**128),
])
def test_decode_single_range_end_is_exact(word, value):
    assert value_word(word) == value
    assert Fraction(c3x.decode(word)) == value


@pytest.mark.parametrize("r, value", [
    (SAT_POS, (2 - TWO**-31) * TWO**127),
    (0x81_00000000, TWO**-127),
    (0x81_FFFFFFFF, (-1 - TWO**-31) * TWO**-127),
    (SAT_NEG, -TWO**128),
])
def test_decode_reg_extended_range_end_is_exact(r, value):
    assert Fraction(c3x.decode_reg(r)) == value


def test_decode_single_zero_exponent_gives_zero_whatever_the_fraction():
    assert c3x.decode(0x80000000) == 0.0
    assert c3x.decode(0x80FFFFFF) == 0.0


@pytest.mark.parametrize("u16, value", [
    (0x0000, Fraction(1)),
    (0x77FF, (2 - TWO**-11) * TWO**7),
    (0x9000, TWO**-7),
    (0x9FFF, (-1 - TWO**-11) * TWO**-7),
    (0x7800, Fraction(-256)),
])
def test_ldf_imm_short_range_end_is_exact(u16, value):
    assert value_reg(c3x.ldf_imm(u16)) == value


def test_ldf_imm_zero_exponent_0x8000_gives_zero_and_sets_z():
    assert c3x.ldf_imm(0x8000, with_flags=True) == (ZERO, ST_Z)


def test_addf_16bit_external_float_example_gives_minus_three():
    """TI §5.3.2: 16-bit float 0x0180 (-4.0), loaded to the word MSBs, plus R1 = 1.0."""
    r1 = c3x.ldf(0x00000000)
    assert c3x.addf(c3x.ldf(0x0180 << 16), r1) == 0x01_C0000000
    assert c3x.decode_reg(0x01_C0000000) == -3.0


# ---------------------------------------------------------------------------------------------
# §3 load, store, conversions


def test_ldf_mem_negative_word_sets_n_only():
    assert c3x.ldf(0xFF800000, with_flags=True) == (0xFF_80000000, ST_N)


def test_ldf_mem_zero_word_sets_z_only():
    assert c3x.ldf(WORD_ZERO, with_flags=True) == (ZERO, ST_Z)


def test_ldf_mem_malformed_zero_keeps_raw_bits_and_sets_z():
    assert c3x.ldf(0x80ABCDEF, with_flags=True) == (0x80_ABCDEF00, ST_Z)


def test_stf_ext_negative_truncates_toward_minus_infinity():
    """§3: STF of -1.0000000005 (register -(1 + 2**-31)) gives -1.0000001 (-(1 + 2**-23))."""
    assert value_reg(0x00_FFFFFFFF) == -(1 + TWO**-31)
    assert c3x.stf(0x00_FFFFFFFF) == 0x00FFFFFF
    assert value_word(0x00FFFFFF) == -(1 + TWO**-23)


def test_stf_ext_positive_drops_low_eight_bits():
    assert c3x.stf(0x00_000000FF) == 0x00000000


@PROP
@given(normal_words)
def test_stf_ldf_normalized_word_round_trips(w):
    assert c3x.stf(c3x.ldf(w)) == w


@PROP
@given(words)
def test_ldf_mem_any_word_equals_oracle_value(w):
    assert value_reg(c3x.ldf(w)) == value_word(w)


@PROP
@given(normal_words, modes)
def test_encode_decode_normalized_word_round_trips(w, mode):
    assert c3x.encode(c3x.decode(w), mode) == w


@PROP
@given(words)
def test_decode_single_any_word_is_exact(w):
    assert Fraction(c3x.decode(w)) == value_word(w)


@PROP
@given(regs)
def test_decode_reg_any_image_is_exact(r):
    assert Fraction(c3x.decode_reg(r)) == value_reg(r)


finite = st.floats(allow_nan=False, allow_infinity=False)
near_ties = st.builds(lambda w, k, s: c3x.decode(w) * (1 + s * 2.0**-k),
                      normal_words, st.integers(23, 26), st.sampled_from([-1, 1]))


@PROP
@given(st.one_of(finite, near_ties, st.floats(-1e-38, 1e-38)), modes)
def test_encode_any_mode_matches_exact_oracle(x, mode):
    assert c3x.encode(x, mode) == o_encode(x, mode)


@pytest.mark.parametrize("mode, want", [("rnd", 0x00000001), ("away", 0x00000001),
                                        ("rne", 0x00000000), ("trunc", 0x00000000)])
def test_encode_positive_exact_tie_follows_mode(mode, want):
    assert c3x.encode(1 + 2.0**-24, mode) == want


@pytest.mark.parametrize("mode, want", [("rnd", 0x00FFFFFF), ("away", 0x00FFFFFE),
                                        ("rne", 0x00FFFFFE), ("trunc", 0x00FFFFFF)])
def test_encode_negative_exact_tie_follows_mode(mode, want):
    # -(1 + 2**-23 + 2**-24): halfway between -(1 + 2**-23) (0x00FFFFFF) and -(1 + 2**-22)
    assert value_word(0x00FFFFFF) == -(1 + TWO**-23)
    assert value_word(0x00FFFFFE) == -(1 + TWO**-22)
    assert c3x.encode(-(1 + 2.0**-23 + 2.0**-24), mode) == want


@PROP
@given(st.floats(min_value=2.0**128, allow_infinity=True), modes)
def test_encode_above_range_saturates_by_sign(x, mode):
    assert c3x.encode(x, mode) == WORD_MAX
    assert c3x.encode(-x, mode) == WORD_MIN


def test_encode_rnd_top_tie_rounds_up_and_saturates():
    assert c3x.encode((2 - 2.0**-24) * 2.0**127) == WORD_MAX


def test_encode_minus_two_to_128_is_representable():
    assert c3x.encode(-(2.0**128)) == WORD_MIN


@PROP
@given(st.floats(min_value=0.0, max_value=2.0**-128, exclude_max=True))
def test_encode_below_range_flushes_to_zero(x):
    assert c3x.encode(x) == WORD_ZERO
    assert c3x.encode(-x) == WORD_ZERO


def test_encode_minus_two_to_minus_127_flushes_to_zero():
    assert c3x.encode(-(2.0**-127)) == WORD_ZERO
    assert c3x.encode(2.0**-127) == 0x81000000


def test_encode_nan_raises_value_error():
    with pytest.raises(ValueError):
        c3x.encode(float("nan"))
    with pytest.raises(ValueError):
        c3x.encode(np.array([1.0, np.nan]))


def test_encode_unknown_mode_raises_value_error():
    with pytest.raises(ValueError):
        c3x.encode(1.0, mode="nearest")


def ieee_value(u):
    return float(np.array([u], dtype=np.uint32).view(np.float32)[0])


@PROP
@given(words.filter(lambda u: 0 < (u >> 23) & 0xFF < 255))
def test_from_ieee32_bits_normal_maps_exactly(u):
    assert value_word(c3x.from_ieee32_bits(u)) == Fraction(ieee_value(u))


@pytest.mark.parametrize("u, word", [(0x3F800000, 0x00000000), (0xBF800000, 0xFF800000),
                                     (0xBFC00000, 0x00C00000), (0x00000000, WORD_ZERO),
                                     (0x80000000, WORD_ZERO), (0x00000001, WORD_ZERO),
                                     (0x7F800000, WORD_MAX), (0xFF800000, WORD_MIN),
                                     (0x7FC00000, WORD_MAX), (0xFFC00000, WORD_MIN)])
def test_from_ieee32_bits_table_5_1_case(u, word):
    assert c3x.from_ieee32_bits(u) == word


@PROP
@given(words.filter(lambda w: sexp(w, 24) >= -126 and w != WORD_MIN))
def test_to_ieee32_bits_in_range_word_maps_exactly(w):
    assert Fraction(ieee_value(c3x.to_ieee32_bits(w))) == value_word(w)


@pytest.mark.parametrize("w, u", [(WORD_ZERO, 0), (0x81000000, 0), (0x81FFFFFF, 0),
                                  (0x81800000, 0), (WORD_MIN, 0xFF800000),
                                  (WORD_MAX, 0x7F7FFFFF)])
def test_to_ieee32_bits_table_5_2_case(w, u):
    assert c3x.to_ieee32_bits(w) == u


# ---------------------------------------------------------------------------------------------
# §3 operations: worked examples and flags


def test_norm_ti_example_5_17_gives_ed_00080000():
    assert c3x.norm(0x00_00001001, with_flags=True) == (0xED_00080000, 0)


def test_rnd_ti_example_gives_07_33c16f00():
    assert c3x.rnd(0x07_33C16EEF, with_flags=True) == (0x07_33C16F00, 0)


def test_addf_ext_overflow_saturates_positive_and_sets_v_lv():
    assert c3x.addf(SAT_POS, SAT_POS, with_flags=True) == (SAT_POS, OVF)


def test_addf_ext_overflow_saturates_negative_and_sets_v_lv_n():
    assert c3x.addf(SAT_NEG, SAT_NEG, with_flags=True) == (SAT_NEG, OVF | ST_N)


def test_addf_ext_underflow_flushes_and_sets_z_uf_luf():
    a, b = reg(1.5 * 2.0**-127), reg(-1.25 * 2.0**-127)
    assert c3x.addf(a, b, with_flags=True) == (ZERO, UNF)


def test_addf_ext_negative_result_sets_n():
    assert c3x.addf(reg(1.0), reg(-3.0), with_flags=True) == (reg(-2.0), ST_N)


def test_addf_ext_zero_operand_returns_other_operand():
    assert c3x.addf(ZERO, reg(-1.5), with_flags=True) == (reg(-1.5), ST_N)


def test_mpyf_ext_overflow_saturates_and_sets_v_lv():
    assert c3x.mpyf(reg(2.0**100), reg(-(2.0**100)), with_flags=True) == (SAT_NEG, OVF | ST_N)


def test_mpyf_ext_underflow_flushes_and_sets_z_uf_luf():
    assert c3x.mpyf(reg(2.0**-100), reg(2.0**-100), with_flags=True) == (ZERO, UNF)


def test_mpyf_ext_zero_operand_gives_zero_and_sets_z_only():
    assert c3x.mpyf(ZERO, SAT_POS, with_flags=True) == (ZERO, ST_Z)


def test_mpyf_ext_truncates_operands_to_24_bits():
    a = 0x00_000000FF                    # 1 + 255 * 2**-31: the low 8 bits do not take part
    assert c3x.mpyf(a, a) == reg(1.0)


def test_mpyf_ext_minus_two_squared_gives_four():
    assert c3x.mpyf(reg(-2.0), reg(-2.0), with_flags=True) == (reg(4.0), 0)


def test_negf_ext_one_gives_minus_one_at_lower_exponent():
    assert c3x.negf(reg(1.0), with_flags=True) == (0xFF_80000000, ST_N)


def test_absf_ext_most_negative_overflows_to_sat_pos():
    assert c3x.absf(SAT_NEG, with_flags=True) == (SAT_POS, OVF)


def test_absf_ext_negative_gives_positive_and_clears_n():
    assert c3x.absf(reg(-1.5), with_flags=True) == (reg(1.5), 0)


def test_rnd_ext_zero_source_sets_uf_luf_and_not_z():
    assert c3x.rnd(ZERO, with_flags=True) == (ZERO, ST_UF | ST_LUF)


def test_rnd_ext_top_carry_saturates_to_most_positive_single():
    assert c3x.rnd(SAT_POS, with_flags=True) == (SAT_POS_SINGLE, OVF)


def test_rnd_ext_carry_past_two_increments_exponent():
    assert c3x.rnd(0x05_7FFFFF80, with_flags=True) == (0x06_00000000, 0)


def test_rnd_ext_exact_half_rounds_toward_plus_infinity():
    assert c3x.rnd(0x00_00000080) == 0x00_00000100       # 1 + 2**-24 -> 1 + 2**-23
    assert c3x.rnd(0x00_FFFFFE80) == 0x00_FFFFFF00       # -(1 + 3 * 2**-24) -> -(1 + 2**-23)


def test_fix_ext_positive_fraction_floors():
    assert c3x.fix(reg(2.5), with_flags=True) == (2, 0)


def test_fix_ext_negative_fraction_floors_toward_minus_infinity():
    assert c3x.fix(reg(-2.5), with_flags=True) == (-3, ST_N)


def test_fix_ext_small_positive_gives_zero_and_sets_z():
    assert c3x.fix(reg(0.5), with_flags=True) == (0, ST_Z)


def test_fix_ext_small_negative_gives_minus_one():
    assert c3x.fix(reg(-0.5), with_flags=True) == (-1, ST_N)


def test_fix_ext_minus_two_to_31_is_exact():
    assert c3x.fix(reg(-(2.0**31)), with_flags=True) == (-2**31, ST_N)


def test_fix_ext_exponent_31_saturates_and_sets_v_lv():
    assert c3x.fix(reg(2.0**31), with_flags=True) == (2**31 - 1, OVF)
    assert c3x.fix(reg(-(2.0**31) - 2), with_flags=True) == (-2**31, OVF | ST_N)


def test_fix_ext_zero_gives_zero_and_sets_z():
    assert c3x.fix(ZERO, with_flags=True) == (0, ST_Z)


def test_float_int_zero_gives_zero_and_sets_z():
    assert c3x.float_(0, with_flags=True) == (ZERO, ST_Z)


def test_float_int_most_negative_is_exact():
    assert c3x.float_(-2**31, with_flags=True) == (0x1E_80000000, ST_N)


def test_float_int_uses_low_32_bits_as_twos_complement():
    assert c3x.float_(0xFFFFFFFF) == c3x.float_(-1) == 0xFF_80000000


def test_cmpf_ext_smaller_minus_larger_sets_n():
    assert c3x.cmpf(reg(1.0), reg(2.0)) == ST_N


def test_cmpf_ext_equal_operands_set_z():
    assert c3x.cmpf(reg(-3.0), reg(-3.0)) == ST_Z


def test_cmpf_ext_overflowing_difference_sets_v_lv():
    assert c3x.cmpf(SAT_POS, SAT_NEG) == OVF


# ---------------------------------------------------------------------------------------------
# §5 decisions, one test each


def test_addf_ext_exact_cancellation_sets_z_only_t1():
    assert c3x.addf(reg(1.0), reg(-1.0), with_flags=True) == (ZERO, ST_Z)


def test_subf_ext_exact_cancellation_sets_z_only_t1():
    assert c3x.subf(reg(6.0), reg(6.0), with_flags=True) == (ZERO, ST_Z)


def test_subf_ext_zero_minus_tiny_gives_exact_negation_t2():
    b = 0x9C_12345678                    # exponent -100, in MAME's [-127, -97] window
    r, st_ = c3x.subf(ZERO, b, with_flags=True)
    assert value_reg(r) == -value_reg(b)
    assert (r, st_) == c3x.negf(b, with_flags=True)


def test_negf_ext_minus_two_to_128_overflows_t3():
    assert c3x.negf(SAT_NEG, with_flags=True) == (SAT_POS, OVF)


def test_subf_ext_far_path_negation_overflows_t3():
    assert c3x.subf(reg(1.0), SAT_NEG, with_flags=True) == (SAT_POS, OVF)


def test_negf_ext_two_to_minus_127_underflows_t4():
    assert c3x.negf(0x81_00000000, with_flags=True) == (ZERO, UNF)


def test_norm_ext_implied_bit_is_removed_t5():
    assert c3x.norm(0x00_00001001) & 0x80000000 == 0


def test_norm_ext_minus_one_mantissa_shifts_by_32_t5():
    assert c3x.norm(0x00_FFFFFFFF, with_flags=True) == (0xE0_80000000, ST_N)


def test_norm_ext_zero_exponent_nonzero_mantissa_sets_uf_not_z_t5():
    assert c3x.norm(0x80_00001001, with_flags=True) == (ZERO, ST_UF | ST_LUF)


def test_norm_ext_zero_mantissa_gives_zero_and_sets_z_t5():
    assert c3x.norm(0x12_00000000, with_flags=True) == (ZERO, ST_Z)


@pytest.mark.parametrize("u16", [0x8001, 0x8800, 0x8FFF])
def test_ldf_imm_exponent_minus_8_is_zero_t6(u16):
    assert c3x.ldf_imm(u16, with_flags=True) == (ZERO, ST_Z)


def test_rnd_ext_within_half_lsb_below_minus_one_gives_minus_one_x1():
    r, st_ = c3x.rnd(0x05_FFFFFF80, with_flags=True)
    assert (r, st_) == (0x04_80000000, ST_N)
    assert value_reg(r) == -32


def test_rnd_ext_x1_at_exponent_minus_127_underflows_x1():
    assert c3x.rnd(0x81_FFFFFFC0, with_flags=True) == (ZERO, ST_UF | ST_LUF)


def test_addf_ext_exponent_gap_32_negative_small_returns_larger_u1():
    assert c3x.addf(reg(1.0), reg(-(2.0**-40)), with_flags=True) == (reg(1.0), 0)


def test_subf_ext_exponent_gap_32_larger_subtrahend_gives_negation_u1():
    assert c3x.subf(reg(2.0**-40), reg(1.0), with_flags=True) == (0xFF_80000000, ST_N)


MALFORMED_ZEROS = [0x80_12345678, 0x80_80000000, 0x80_FFFFFFFF]


@pytest.mark.parametrize("junk", MALFORMED_ZEROS)
def test_addf_ext_malformed_zero_operand_returns_other_operand_u2(junk):
    assert c3x.addf(junk, reg(1.5), with_flags=True) == (reg(1.5), 0)
    assert c3x.addf(reg(1.5), junk, with_flags=True) == (reg(1.5), 0)


@pytest.mark.parametrize("junk", MALFORMED_ZEROS)
def test_addf_ext_two_malformed_zeros_give_canonical_zero_u2(junk):
    assert c3x.addf(junk, junk, with_flags=True) == (ZERO, ST_Z)


@pytest.mark.parametrize("junk", MALFORMED_ZEROS)
def test_subf_ext_malformed_zero_is_value_zero_u2(junk):
    assert c3x.subf(junk, junk, with_flags=True) == (ZERO, ST_Z)
    assert c3x.subf(reg(1.5), junk, with_flags=True) == (reg(1.5), 0)
    assert c3x.subf(junk, reg(1.5), with_flags=True) == (reg(-1.5), ST_N)


@pytest.mark.parametrize("junk", MALFORMED_ZEROS)
def test_mpyf_ext_malformed_zero_operand_gives_canonical_zero_u2(junk):
    assert c3x.mpyf(junk, reg(3.0), with_flags=True) == (ZERO, ST_Z)


def test_subf_ext_aligns_before_subtracting_u3():
    a, b = reg(2.0), 0x00_00000001     # b = 1 + 2**-31, shifted right once by floor
    assert c3x.subf(a, b) == reg(1.0)
    assert c3x.addf(a, c3x.negf(b)) == 0xFF_7FFFFFFC


# ---------------------------------------------------------------------------------------------
# properties: exact oracle, §3 bounds, symmetry


@PROP_CORE
@given(pairs())
def test_addf_ext_random_operands_match_oracle(ab):
    assert c3x.addf(*ab, with_flags=True) == o_addsub(*ab, +1)


@PROP_CORE
@given(pairs())
def test_subf_ext_random_operands_match_oracle(ab):
    assert c3x.subf(*ab, with_flags=True) == o_addsub(*ab, -1)


@PROP
@given(pairs())
def test_cmpf_ext_random_operands_give_subf_flags(ab):
    assert c3x.cmpf(*ab) == o_addsub(*ab, -1)[1]


@PROP_CORE
@given(operands, operands)
def test_mpyf_ext_random_operands_match_oracle(a, b):
    assert c3x.mpyf(a, b, with_flags=True) == o_mpyf(a, b)


@pytest.mark.parametrize("name, oracle", [("negf", o_negf), ("absf", o_absf), ("rnd", o_rnd),
                                          ("norm", o_norm), ("fix", o_fix)])
@PROP
@given(a=operands)
def test_unary_ext_random_operand_matches_oracle(name, oracle, a):
    assert getattr(c3x, name)(a, with_flags=True) == oracle(a)


@PROP
@given(st.one_of(st.integers(-2**31, 2**31 - 1), st.integers(0, M32)))
def test_float_int_random_matches_oracle(i):
    assert c3x.float_(i, with_flags=True) == o_float(i)


@PROP
@given(pairs())
def test_addf_ext_commutative(ab):
    a, b = ab
    assert c3x.addf(a, b, with_flags=True) == c3x.addf(b, a, with_flags=True)


@PROP
@given(operands, operands)
def test_mpyf_ext_commutative(a, b):
    assert c3x.mpyf(a, b, with_flags=True) == c3x.mpyf(b, a, with_flags=True)


def ulp_and_shift(r, a, b):
    """ulp of a normalized result and k = its normalization left shift vs max(ea, eb)."""
    er = sexp(r, 32)
    return TWO**(er - 31), max(0, max(sexp(a, 32), sexp(b, 32)) - er)


def in_range_result(r, st_):
    return not (st_ & (ST_V | ST_UF)) and r != ZERO


def gap_below_32(a, b):
    return abs(sexp(a, 32) - sexp(b, 32)) < 32


@PROP
@given(pairs().filter(lambda ab: gap_below_32(*ab)))
def test_addf_ext_error_within_truncation_bound(ab):
    """§3: exact - R in [0, 2**k) ulp, k = normalization left shift (no guard bits)."""
    a, b = ab
    r, st_ = c3x.addf(a, b, with_flags=True)
    if in_range_result(r, st_) and value_reg(a) and value_reg(b):
        ulp, k = ulp_and_shift(r, a, b)
        err = (value_reg(a) + value_reg(b) - value_reg(r)) / ulp
        assert 0 <= err < 2**k


@PROP
@given(pairs().filter(lambda ab: gap_below_32(*ab)))
def test_subf_ext_error_within_truncation_bound(ab):
    """§3: exact - R in (-2**k, 2**k) ulp."""
    a, b = ab
    r, st_ = c3x.subf(a, b, with_flags=True)
    if in_range_result(r, st_) and value_reg(a) and value_reg(b):
        ulp, k = ulp_and_shift(r, a, b)
        err = (value_reg(a) - value_reg(b) - value_reg(r)) / ulp
        assert -(2**k) < err < 2**k


@PROP
@given(regs, regs)
def test_mpyf_ext_error_within_truncation_bound(a, b):
    """§3: exact - R in [0, 1) ulp of the product of the truncated 24-bit operands."""
    r, st_ = c3x.mpyf(a, b, with_flags=True)
    if in_range_result(r, st_):
        err = (trunc24(a) * trunc24(b) - value_reg(r)) / TWO**(sexp(r, 32) - 31)
        assert 0 <= err < 1


@PROP
@given(st.integers(127 - 40, 127), mans, st.integers(127 - 40, 127), mans)
def test_mpyf_ext_large_exponents_saturate_by_sign(ea, ma, eb, mb):
    a, b = ((ea & 0xFF) << 32) | ma, ((eb & 0xFF) << 32) | mb
    r, st_ = c3x.mpyf(a, b, with_flags=True)
    assert r == (SAT_NEG if (ma ^ mb) >> 31 else SAT_POS)
    assert st_ & OVF == OVF


@PROP
@given(st.integers(-127, -127 + 40), mans, st.integers(-127, -127 + 40), mans)
def test_mpyf_ext_small_exponents_flush_to_zero(ea, ma, eb, mb):
    a, b = ((ea & 0xFF) << 32) | ma, ((eb & 0xFF) << 32) | mb
    assert c3x.mpyf(a, b, with_flags=True) == (ZERO, UNF)


# ---------------------------------------------------------------------------------------------
# arrays and compiled kernels


RNG_SEED = 20001


def random_regs(rng, n):
    """Register images spread over every exponent, with a share of edge mantissas."""
    e = rng.integers(-127, 128, n)
    m = rng.integers(0, 2**32, n)
    edge = rng.random(n) < 0.2
    m[edge] = rng.choice(MAN_EDGE, edge.sum())
    r = ((e & 0xFF) << 32) | m
    r[rng.random(n) < 0.03] = ZERO
    return r.astype(np.int64)


def random_pairs(rng, n):
    a = random_regs(rng, n)
    b = random_regs(rng, n)
    near = rng.random(n) < 0.5                       # close exponents, and cancellations
    eb = np.clip(((a >> 32) ^ 0x80) - 0x80 + rng.integers(-3, 4, n), -127, 127)
    b[near] = (((eb & 0xFF) << 32) | (a & M32) ^ rng.integers(0, 256, n))[near]
    return a, b


BINARY = ["addf", "subf", "mpyf"]
UNARY = ["negf", "absf", "rnd", "norm", "fix", "float_", "ldf", "ldf_imm"]


@pytest.mark.parametrize("name", BINARY)
def test_binary_array_equals_scalar_path(name):
    a, b = random_pairs(np.random.default_rng(RNG_SEED), 2000)
    fn = getattr(c3x, name)
    r, s = fn(a, b, with_flags=True)
    assert r.dtype == np.int64 and s.dtype == np.int64
    want = [fn(int(x), int(y), with_flags=True) for x, y in zip(a, b)]
    assert list(zip(r.tolist(), s.tolist())) == want
    assert c3x.cmpf(a, b).tolist() == [w[1] for w in [c3x.subf(int(x), int(y), with_flags=True)
                                                      for x, y in zip(a, b)]]


@pytest.mark.parametrize("name", UNARY)
def test_unary_array_equals_scalar_path(name):
    a = random_regs(np.random.default_rng(RNG_SEED), 3000)
    fn = getattr(c3x, name)
    r, s = fn(a, with_flags=True)
    assert r.dtype == np.int64
    assert list(zip(r.tolist(), s.tolist())) == [fn(int(x), with_flags=True) for x in a]


@pytest.mark.parametrize("name", ["stf", "decode", "decode_reg", "from_ieee32_bits",
                                  "to_ieee32_bits"])
def test_plain_array_equals_scalar_path(name):
    a = random_regs(np.random.default_rng(RNG_SEED), 3000)
    if name != "decode_reg":
        a = a & M32
    fn = getattr(c3x, name)
    got = fn(a)
    assert got.dtype == (np.float64 if name.startswith("decode") else np.int64)
    assert got.tolist() == [fn(int(x)) for x in a]


@pytest.mark.parametrize("mode", sorted(c3x.ENCODE_MODES))
def test_encode_array_equals_scalar_path(mode):
    rng = np.random.default_rng(RNG_SEED)
    x = rng.standard_normal(3000) * np.exp2(rng.integers(-140, 140, 3000))
    got = c3x.encode(x, mode)
    assert got.dtype == np.int64
    assert got.tolist() == [c3x.encode(float(v), mode) for v in x]


def test_array_inputs_accept_unsigned_dtypes_and_broadcast():
    words = np.array([0x00000000, 0xFF800000, 0x80000000], dtype=np.uint32)
    r = c3x.ldf(words)
    assert r.dtype == np.int64 and r.tolist() == [0, 0xFF_80000000, ZERO]
    assert c3x.addf(r.astype(np.uint64), reg(1.0)).tolist() == [reg(2.0), ZERO, reg(1.0)]
    assert c3x.stf(r).tolist() == words.tolist()
    assert c3x.addf(np.zeros((2, 3), np.int64), r).shape == (2, 3)


def test_array_random_pairs_match_oracle():
    a, b = random_pairs(np.random.default_rng(RNG_SEED + 1), 3000)
    for name, oracle in [("addf", lambda x, y: o_addsub(x, y, 1)),
                         ("subf", lambda x, y: o_addsub(x, y, -1)), ("mpyf", o_mpyf)]:
        r, s = getattr(c3x, name)(a, b, with_flags=True)
        want = [oracle(int(x), int(y)) for x, y in zip(a, b)]
        assert list(zip(r.tolist(), s.tolist())) == want, name


KERNELS_2 = [c3x.addf_st, c3x.subf_st, c3x.mpyf_st, c3x.cmpf_st]
KERNELS_1 = [c3x.negf_st, c3x.absf_st, c3x.rnd_st, c3x.norm_st, c3x.fix_st, c3x.float_st,
             c3x.ldf_st, c3x.ldf_imm_st, c3x.stf_k, c3x.decode_k, c3x.decode_reg_k,
             c3x.from_ieee32_bits_k, c3x.to_ieee32_bits_k, c3x._man, c3x._exp, c3x._sext32]


@pytest.mark.parametrize("kernel", KERNELS_2, ids=lambda k: k.__name__)
def test_binary_kernel_compiled_equals_python(kernel):
    a, b = random_pairs(np.random.default_rng(RNG_SEED + 2), 1500)
    for x, y in zip(a.tolist(), b.tolist()):
        assert kernel(x, y) == kernel.py_func(x, y)


@pytest.mark.parametrize("kernel", KERNELS_1, ids=lambda k: k.__name__)
def test_unary_kernel_compiled_equals_python(kernel):
    for x in random_regs(np.random.default_rng(RNG_SEED + 3), 1500).tolist():
        assert kernel(x) == kernel.py_func(x)


def test_unpacked_store_is_the_stored_word_loaded_back():
    """stored_u, the STF + LDF of the generated code's unpacked values, gives the register
    LDF(STF(r)) of every image, zero (with its raw mantissa) and the saturated ones included."""
    regs = random_regs(np.random.default_rng(RNG_SEED + 7), 3000).tolist()
    for r in regs + [ZERO, ZERO | 0x1234567F, SAT_POS, SAT_NEG, SAT_POS_SINGLE]:
        m, e = c3x._unpack(r)
        assert c3x._pack(c3x.stored_u(m), e) == c3x.ldf_st(c3x.stf_k(r))[0], hex(r)


def test_normalize_kernel_compiled_equals_python():
    rng = np.random.default_rng(RNG_SEED + 4)
    s = rng.integers(-2**50, 2**50, 2000) >> rng.integers(0, 50, 2000)
    e = rng.integers(-300, 300, 2000)
    for x, y in zip(s.tolist(), e.tolist()):
        if x:
            assert c3x._normalize(x, y) == c3x._normalize.py_func(x, y)


@pytest.mark.parametrize("mode", sorted(c3x.ENCODE_MODES.values()))
def test_encode_kernel_compiled_equals_python(mode):
    rng = np.random.default_rng(RNG_SEED + 5)
    for x in (rng.standard_normal(1500) * np.exp2(rng.integers(-140, 140, 1500))).tolist():
        assert c3x.encode_k(x, mode) == c3x.encode_k.py_func(x, mode)


def test_kernels_callable_from_njit_code_give_the_same_bits():
    from numba import njit

    @njit
    def mac(x, y, acc):
        flags = 0
        for i in range(x.size):
            p, s1 = c3x.mpyf_st(x[i], y[i])
            acc, s2 = c3x.addf_st(acc, p)
            flags |= s1 | s2
        return c3x.stf_k(acc), flags

    a, b = random_pairs(np.random.default_rng(RNG_SEED + 6), 200)
    acc, flags = ZERO, 0
    for x, y in zip(a.tolist(), b.tolist()):
        p, s1 = c3x.mpyf(x, y, with_flags=True)
        acc, s2 = c3x.addf(acc, p, with_flags=True)
        flags |= s1 | s2
    assert mac(a, b, ZERO) == (c3x.stf(acc), flags)
