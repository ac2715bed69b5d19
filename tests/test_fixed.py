# test_fixed.py - dsp.formats.fixed(_ops) against exact rationals, fxpmath, hand tables, a C3x model
"""Tests of the integer-backed fixed-point core ``dsp.formats.fixed``.

Oracles: (a) ``fractions.Fraction`` arithmetic with the rounding rules written
independently (``math.floor``, ``math.trunc``, ``round`` = ties-to-even,
``floor(v + 1/2)``); (b) fxpmath 0.4.10 on its scalar path inside the domain
where it is exact (words <= 32 with 0 <= frac < word; products <= 52 bits),
with HALF_UP fed as integers biased by half an LSB (fxpmath has no such
mode); (c) hand-computed tie tables per mode, both signs.
"""

import math
import warnings
from fractions import Fraction

import fxpmath
import numpy as np
import pytest
from fxpmath import Fxp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dsp.formats.fixed import (
    FixedStatus,
    Overflow,
    QFormat,
    Rounding,
    add,
    compare,
    format_raw,
    from_float,
    mac,
    mul,
    neg,
    product_format,
    quantize,
    shift_left,
    shift_right,
    sub,
    to_float,
)
from dsp.formats.fixed_ops import (
    add_ops,
    compare_ops,
    mac_ops,
    mpy_ops,
    neg_ops,
    quantize_ops,
    sub_ops,
)

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MODES = [(r, o) for r in Rounding for o in Overflow]
MODE_IDS = [f"{r.name}-{o.name}" for r, o in MODES]
SAT, WRAP = Overflow.SATURATE, Overflow.WRAP
Q31, Q15, Q3232 = QFormat(32, 31), QFormat(16, 15), QFormat(64, 32)


# ---------------------------------------------------------------- oracles

def round_exact(v: Fraction, rounding: Rounding) -> int:
    """Rounding of an exact rational, written independently of dsp.formats.fixed."""
    if rounding is Rounding.FLOOR:
        return math.floor(v)
    if rounding is Rounding.TOWARD_ZERO:
        return math.trunc(v)
    if rounding is Rounding.HALF_UP:
        return math.floor(v + Fraction(1, 2))
    if rounding is Rounding.HALF_EVEN:
        return round(v)  # Fraction.__round__ ties to even
    magnitude = math.floor(abs(v) + Fraction(1, 2))  # HALF_AWAY
    return -magnitude if v < 0 else magnitude


def fit_exact(n: int, q: QFormat, overflow: Overflow) -> tuple[int, int]:
    if q.min_raw <= n <= q.max_raw:
        return n, 0
    if overflow is SAT:
        return min(max(n, q.min_raw), q.max_raw), 1
    return (n - q.min_raw) % (1 << q.word) + q.min_raw, 1


def value(raw: int, frac: int) -> Fraction:
    return Fraction(raw) * Fraction(2) ** -frac


def oracle(v: Fraction, q: QFormat, rounding: Rounding, overflow: Overflow):
    return fit_exact(round_exact(v * Fraction(2) ** q.frac, rounding), q, overflow)


def fxp_requant(raw: int, sw: int, sf: int, dst: QFormat, rounding, overflow) -> int:
    """fxpmath scalar requantization; HALF_UP as floor of the half-LSB-biased raw."""
    mode = {Rounding.FLOOR: "floor", Rounding.TOWARD_ZERO: "fix",
            Rounding.HALF_EVEN: "around", Rounding.HALF_UP: "floor"}[rounding]
    shift = sf - dst.frac
    if rounding is Rounding.HALF_UP and shift > 0:
        raw, sw = raw + (1 << (shift - 1)), sw + 1
    src = Fxp(None, True, sw, sf)
    src.set_val(raw, raw=True)
    ov = "saturate" if overflow is SAT else "wrap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return int(Fxp(src, True, dst.word, dst.frac, rounding=mode, overflow=ov).val)


# ------------------------------------------------------------- strategies

@st.composite
def qformats(draw, max_word=64, frac_slack=8):
    word = draw(st.integers(2, max_word))
    return QFormat(word, draw(st.integers(-frac_slack, word + frac_slack)))


def raws(q: QFormat):
    return st.integers(q.min_raw, q.max_raw)


@st.composite
def format_and_raws(draw, max_word=64, n=1, frac_slack=8):
    q = draw(qformats(max_word, frac_slack))
    return q, [draw(raws(q)) for _ in range(n)]


def arr(values):
    return np.array(values, dtype=np.int64)


# ------------------------------------------------------------------ QFormat

def test_qformat_parse_q1_31_gives_word32_frac31():
    assert QFormat.parse("q1.31") == QFormat(32, 31)
    assert QFormat.parse("Q16.16") == QFormat(32, 16)


def test_qformat_parse_negative_int_bits_gives_frac_above_word():
    q = QFormat.parse("q-3.19")
    assert (q.word, q.frac, q.int_bits, str(q)) == (16, 19, -3, "Q-3.19")


def test_qformat_parse_garbage_raises_value_error():
    with pytest.raises(ValueError, match="not a Q format"):
        QFormat.parse("s32/31")


@pytest.mark.parametrize("word", [1, 65, 32.0, True])
def test_qformat_bad_word_raises_value_error(word):
    with pytest.raises(ValueError, match="word"):
        QFormat(word, 0)


def test_qformat_q1_15_properties_give_range_and_lsb():
    assert (Q15.min_raw, Q15.max_raw) == (-32768, 32767)
    assert Q15.lsb == Fraction(1, 32768) and Q15.lsb_float == 2.0 ** -15
    assert QFormat(8, -2).lsb == 4


@pytest.mark.parametrize("raw, q, text", [
    (1 << 30, Q31, "Q(0x40000000, Q1.31)"),
    (-1, QFormat(12, 4), "Q(0xFFF, Q8.4)"),
    (-(1 << 63), QFormat(64, 63), "Q(0x8000000000000000, Q1.63)"),
    (5, QFormat(3, 0), "Q(0x5, Q3.0)"),
])
def test_format_raw_shows_twos_complement_bits(raw, q, text):
    assert format_raw(raw, q) == text


def test_product_format_q1_31_squared_is_q2_62():
    assert product_format(Q31, Q31) == (64, 62)


# -------------------------------------------------------- hand tie tables

TIE_VALUES = [-2.5, -1.5, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.5, 2.5]
TIE_TABLE = {  # value (in units of the destination LSB) -> result, per mode
    Rounding.FLOOR:       [-3, -2, -1, -1, -1, 0, 0, 0, 1, 2],
    Rounding.TOWARD_ZERO: [-2, -1, 0, 0, 0, 0, 0, 0, 1, 2],
    Rounding.HALF_UP:     [-2, -1, -1, 0, 0, 0, 1, 1, 2, 3],
    Rounding.HALF_EVEN:   [-2, -2, -1, 0, 0, 0, 0, 1, 2, 2],
    Rounding.HALF_AWAY:   [-3, -2, -1, -1, 0, 0, 1, 1, 2, 3],
}


@pytest.mark.parametrize("rounding", list(Rounding), ids=lambda r: r.name)
def test_quantize_tie_table_q6_2_to_q8_0_matches_hand_values(rounding):
    src = [int(v * 4) for v in TIE_VALUES]  # Q6.2 raws
    want = TIE_TABLE[rounding]
    assert [quantize(r, 2, QFormat(8, 0), rounding, SAT) for r in src] == want
    assert quantize(arr(src), 2, QFormat(8, 0), rounding, SAT).tolist() == want


@pytest.mark.parametrize("rounding", list(Rounding), ids=lambda r: r.name)
def test_quantize_tie_table_wide_shift_matches_hand_values(rounding):
    # Q?.70 -> Q.0: the int64 path cannot hold 2**70, so this exercises the fallback
    src = [int(v * 4) << 68 for v in TIE_VALUES]
    want = TIE_TABLE[rounding]
    assert [quantize(r, 70, QFormat(8, 0), rounding, SAT) for r in src] == want
    assert quantize(np.array(src, dtype=object), 70, QFormat(8, 0), rounding, SAT).tolist() == want


@pytest.mark.parametrize("rounding", list(Rounding), ids=lambda r: r.name)
def test_from_float_tie_table_matches_hand_values(rounding):
    got = [from_float(v, QFormat(8, 0), rounding, SAT) for v in TIE_VALUES]
    assert got == TIE_TABLE[rounding]
    assert from_float(np.array(TIE_VALUES), QFormat(8, 0), rounding, SAT).tolist() == got


# ------------------------------------------------------- quantize: oracles

@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(dst=qformats(), raw=st.integers(-(1 << 130), 1 << 130), src_frac=st.integers(-70, 140))
def test_quantize_any_raw_matches_fraction_oracle(rounding, overflow, dst, raw, src_frac):
    want, n = oracle(value(raw, src_frac), dst, rounding, overflow)
    status = FixedStatus()
    assert quantize(raw, src_frac, dst, rounding, overflow, status) == want
    assert status.overflows == n and status.by_op["quantize"] == n


@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(dst=qformats(), k=st.integers(-(1 << 40), 1 << 40), shift=st.integers(1, 80))
def test_quantize_exact_ties_match_fraction_oracle(rounding, overflow, dst, k, shift):
    raw = (k << shift) + (1 << (shift - 1))  # exactly half an LSB above k
    src_frac = dst.frac + shift
    assert quantize(raw, src_frac, dst, rounding, overflow) == \
        oracle(value(raw, src_frac), dst, rounding, overflow)[0]


@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(data=st.data())
def test_quantize_int64_array_equals_scalar_path(rounding, overflow, data):
    src_frac = data.draw(st.integers(-70, 130))
    dst = data.draw(qformats())
    values = data.draw(st.lists(st.integers(-(1 << 63), (1 << 63) - 1), min_size=1, max_size=12))
    s_arr, s_sc = FixedStatus(), FixedStatus()
    got = quantize(arr(values), src_frac, dst, rounding, overflow, s_arr)
    want = [quantize(v, src_frac, dst, rounding, overflow, s_sc) for v in values]
    assert got.dtype == np.int64 and got.tolist() == want
    assert s_arr.overflows == s_sc.overflows


@pytest.mark.parametrize("rounding, overflow",
                         [m for m in MODES if m[0] is not Rounding.HALF_AWAY],
                         ids=[i for i in MODE_IDS if not i.startswith("HALF_AWAY")])
@FAST
@given(src=format_and_raws(max_word=32, frac_slack=0), dst=qformats(32, 0))
def test_quantize_narrow_formats_match_fxpmath_scalar(rounding, overflow, src, dst):
    (q, (raw,)) = src
    if q.frac >= q.word or dst.frac >= dst.word or q.frac < 0 or dst.frac < 0:
        return  # outside the domain where fxpmath 0.4.10 is exact
    want = fxp_requant(raw, q.word, q.frac, dst, rounding, overflow)
    assert quantize(raw, q.frac, dst, rounding, overflow) == want


def test_quantize_negative_shift_int64_past_64_bits_saturates_and_counts():
    status = FixedStatus()
    got = quantize(arr([1, -1, 0]), 0, QFormat(64, 70), Rounding.FLOOR, SAT, status)
    assert got.tolist() == [(1 << 63) - 1, -(1 << 63), 0] and status.overflows == 2
    assert quantize(arr([1, -1, 0]), 0, QFormat(64, 70), Rounding.FLOOR, WRAP).tolist() == [0, 0, 0]


def test_quantize_float_array_raises_type_error():
    with pytest.raises(TypeError, match="integers"):
        quantize(np.array([1.0]), 0, Q15, Rounding.FLOOR, SAT)


# ----------------------------------------------------- add, sub, neg

@pytest.mark.parametrize("overflow", list(Overflow), ids=lambda o: o.name)
@FAST
@given(fr=format_and_raws(n=2))
def test_add_sub_match_fraction_oracle_and_count(overflow, fr):
    q, (a, b) = fr
    for op, exact in ((add, a + b), (sub, a - b)):
        status = FixedStatus()
        want, n = fit_exact(exact, q, overflow)
        assert op(a, b, q, overflow, status) == want
        assert status.overflows == n and status.by_op[op.__name__] == n


@pytest.mark.parametrize("overflow", list(Overflow), ids=lambda o: o.name)
@FAST
@given(data=st.data())
def test_add_sub_neg_int64_arrays_equal_scalar_path(overflow, data):
    q = data.draw(qformats())
    a = data.draw(st.lists(raws(q), min_size=1, max_size=10))
    b = data.draw(st.lists(raws(q), min_size=len(a), max_size=len(a)))
    for op in (add, sub):
        s_arr, s_sc = FixedStatus(), FixedStatus()
        got = op(arr(a), arr(b), q, overflow, s_arr)
        assert got.tolist() == [op(x, y, q, overflow, s_sc) for x, y in zip(a, b)]
        assert s_arr.overflows == s_sc.overflows
    assert neg(arr(a), q, overflow).tolist() == [neg(x, q, overflow) for x in a]


@pytest.mark.parametrize("op, a, b, sat, wrap", [
    (add, (1 << 63) - 1, (1 << 63) - 1, (1 << 63) - 1, -2),
    (add, -(1 << 63), -(1 << 63), -(1 << 63), 0),
    (sub, -(1 << 63), 1, -(1 << 63), (1 << 63) - 1),
    (sub, (1 << 63) - 1, -(1 << 63), (1 << 63) - 1, -1),
])
def test_add_sub_q32_32_int64_carry_out_saturates_or_wraps(op, a, b, sat, wrap):
    status = FixedStatus()
    assert op(arr([a]), arr([b]), Q3232, SAT, status).tolist() == [sat]
    assert op(arr([a]), arr([b]), Q3232, WRAP).tolist() == [wrap]
    assert op(a, b, Q3232, WRAP) == wrap and status.overflows == 1


@pytest.mark.parametrize("q", [Q15, Q31, QFormat(64, 63)], ids=str)
def test_neg_min_raw_saturates_to_max_and_counts(q):
    status = FixedStatus()
    assert neg(q.min_raw, q, SAT, status) == q.max_raw
    assert neg(arr([q.min_raw, 3]), q, SAT, status).tolist() == [q.max_raw, -3]
    assert neg(q.min_raw, q, WRAP) == q.min_raw
    assert status.overflows == 2 and status.by_op["neg"] == 2


def test_add_operand_out_of_range_raises_value_error():
    with pytest.raises(ValueError, match="Q1.15"):
        add(40000, 0, Q15, SAT)
    with pytest.raises(ValueError, match="Q1.15"):
        add(arr([0, -40000]), 0, Q15, SAT)


def test_add_scalar_with_array_broadcasts():
    assert add(3, arr([1, 32767]), Q15, SAT).tolist() == [4, 32767]


# ------------------------------------------------------------------ mul

@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(fa=format_and_raws(), fb=format_and_raws(), dst=qformats())
def test_mul_any_formats_match_fraction_oracle(rounding, overflow, fa, fb, dst):
    (qa, (a,)), (qb, (b,)) = fa, fb
    status = FixedStatus()
    want, n = oracle(value(a, qa.frac) * value(b, qb.frac), dst, rounding, overflow)
    assert mul(a, b, qa, qb, dst, rounding, overflow, status) == want
    assert status.by_op["mul"] == n


@pytest.mark.parametrize("rounding, overflow",
                         [m for m in MODES if m[0] is not Rounding.HALF_AWAY],
                         ids=[i for i in MODE_IDS if not i.startswith("HALF_AWAY")])
@FAST
@given(fa=format_and_raws(26, frac_slack=0), fb=format_and_raws(26, frac_slack=0),
       dst=qformats(26, 0))
def test_mul_narrow_formats_match_fxpmath_scalar(rounding, overflow, fa, fb, dst):
    (qa, (a,)), (qb, (b,)) = fa, fb
    if min(qa.frac, qb.frac, dst.frac) < 0 or dst.frac >= dst.word:
        return  # outside the domain where fxpmath 0.4.10 is exact
    wp, fp = product_format(qa, qb)
    want = fxp_requant(a * b, wp, fp, dst, rounding, overflow)
    assert mul(a, b, qa, qb, dst, rounding, overflow) == want


@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(data=st.data())
def test_mul_int64_arrays_equal_scalar_path(rounding, overflow, data):
    qa, qb, dst = data.draw(qformats()), data.draw(qformats()), data.draw(qformats())
    a = data.draw(st.lists(raws(qa), min_size=1, max_size=8))
    b = data.draw(st.lists(raws(qb), min_size=len(a), max_size=len(a)))
    s_arr, s_sc = FixedStatus(), FixedStatus()
    got = mul(arr(a), arr(b), qa, qb, dst, rounding, overflow, s_arr)
    want = [mul(x, y, qa, qb, dst, rounding, overflow, s_sc) for x, y in zip(a, b)]
    assert got.dtype == np.int64 and got.tolist() == want
    assert s_arr.overflows == s_sc.overflows


def test_mul_q32_32_squared_falls_back_past_int64_exactly():
    # Q32.32 x Q32.32 -> Q64.64 (128 bits) -> HALF_EVEN -> Q32.32 (SAT)
    a = [(3 << 32) + 12345, -(7 << 32) - 999, (1 << 63) - 1, -(1 << 63), 1 << 31]
    got = mul(arr(a), arr(a), Q3232, Q3232, Q3232, Rounding.HALF_EVEN, SAT)
    want = [fit_exact(round_exact(Fraction(x * x, 1 << 32), Rounding.HALF_EVEN), Q3232, SAT)[0]
            for x in a]
    assert got.tolist() == want


def test_mul_q1_63_min_squared_saturates_and_counts():
    # Q1.63 x Q1.63 -> Q2.126 -> FLOOR -> Q1.63: (-1) * (-1) = +1 overflows
    q, status = QFormat(64, 63), FixedStatus()
    got = mul(arr([q.min_raw, q.min_raw]), arr([q.min_raw, 1]), q, q, q, Rounding.FLOOR, SAT,
              status)
    assert got.tolist() == [q.max_raw, -1] and status.overflows == 1


def test_mul_q1_31_half_up_matches_add_half_then_shift():
    # Q1.31 x Q1.31 -> Q2.62 -> HALF_UP -> Q1.31 (SAT): (a*b + 2**30) >> 31
    rng = np.random.default_rng(7)
    a = rng.integers(-(1 << 31), 1 << 31, 500)
    b = rng.integers(-(1 << 31), 1 << 31, 500)
    want = np.clip((a * b + (1 << 30)) >> 31, Q31.min_raw, Q31.max_raw)
    assert np.array_equal(mul(a, b, Q31, Q31, Q31, Rounding.HALF_UP, SAT), want)


# ------------------------------------------------------------------ mac

def mac_oracle(acc, a, b, qacc, qa, qb, rounding, overflow):
    p = round_exact(value(a * b, qa.frac + qb.frac) * Fraction(2) ** qacc.frac, rounding)
    return fit_exact(acc + p, qacc, overflow)


@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(fz=format_and_raws(), fa=format_and_raws(), fb=format_and_raws())
def test_mac_any_formats_match_fraction_oracle(rounding, overflow, fz, fa, fb):
    (qacc, (z,)), (qa, (a,)), (qb, (b,)) = fz, fa, fb
    status = FixedStatus()
    want, n = mac_oracle(z, a, b, qacc, qa, qb, rounding, overflow)
    assert mac(z, a, b, qacc, qa, qb, rounding, overflow, status) == want
    assert status.by_op["mac"] == n


@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(data=st.data())
def test_mac_int64_arrays_equal_scalar_path(rounding, overflow, data):
    qacc, qa, qb = data.draw(qformats()), data.draw(qformats()), data.draw(qformats())
    z = data.draw(st.lists(raws(qacc), min_size=1, max_size=8))
    a = data.draw(st.lists(raws(qa), min_size=len(z), max_size=len(z)))
    b = data.draw(st.lists(raws(qb), min_size=len(z), max_size=len(z)))
    s_arr, s_sc = FixedStatus(), FixedStatus()
    got = mac(arr(z), arr(a), arr(b), qacc, qa, qb, rounding, overflow, s_arr)
    want = [mac(*t, qacc, qa, qb, rounding, overflow, s_sc) for t in zip(z, a, b)]
    assert got.tolist() == want and s_arr.overflows == s_sc.overflows


def test_mac_q1_31_into_q8_56_accumulates_dot_product_exactly():
    # Q1.31 x Q1.31 -> Q2.62 -> HALF_UP -> Q8.56 accumulator (SAT), 64 bits
    rng = np.random.default_rng(3)
    qacc = QFormat(64, 56)
    a, b = rng.integers(-(1 << 31), 1 << 31, (2, 40))
    acc = np.zeros(1, dtype=np.int64)
    exact = 0
    for x, y in zip(a, b):
        acc = mac(acc, arr([x]), arr([y]), qacc, Q31, Q31, Rounding.HALF_UP, SAT)
        exact += math.floor(Fraction(int(x) * int(y), 1 << 6) + Fraction(1, 2))
    assert acc.tolist() == [exact]


def test_mac_64_bit_accumulator_overflow_saturates_and_counts():
    qacc, status = QFormat(64, 62), FixedStatus()
    got = mac(arr([qacc.max_raw]), arr([Q31.max_raw]), arr([Q31.max_raw]),
              qacc, Q31, Q31, Rounding.FLOOR, SAT, status)
    assert got.tolist() == [qacc.max_raw] and status.by_op["mac"] == 1


# ------------------------------------------------------ shifts, compare

@pytest.mark.parametrize("overflow", list(Overflow), ids=lambda o: o.name)
@FAST
@given(fr=format_and_raws(n=1), count=st.integers(0, 80))
def test_shift_left_matches_oracle_scalar_and_array(overflow, fr, count):
    q, (a,) = fr
    want, n = fit_exact(a << count, q, overflow)
    status = FixedStatus()
    assert shift_left(a, count, q, overflow, status) == want
    assert shift_left(arr([a]), count, q, overflow, status).tolist() == [want]
    assert status.by_op["shift_left"] == 2 * n


@pytest.mark.parametrize("rounding", list(Rounding), ids=lambda r: r.name)
@FAST
@given(fr=format_and_raws(n=1), count=st.integers(0, 80))
def test_shift_right_matches_oracle_scalar_and_array(rounding, fr, count):
    q, (a,) = fr
    want = round_exact(Fraction(a, 1 << count), rounding)
    assert shift_right(a, count, q, rounding) == want
    assert shift_right(arr([a]), count, q, rounding).tolist() == [want]


def test_shift_left_negative_count_raises_value_error():
    with pytest.raises(ValueError, match="shift count"):
        shift_left(1, -1, Q15, SAT)


@FAST
@given(fa=format_and_raws(n=2), fb=format_and_raws(n=1))
def test_compare_across_formats_matches_fraction_sign(fa, fb):
    (qa, (a, a2)), (qb, (b,)) = fa, fb
    d = value(a, qa.frac) - value(b, qb.frac)
    want = (d > 0) - (d < 0)
    assert compare(a, b, qa, qb) == want
    assert compare(arr([a, a2]), b, qa, qb).tolist()[0] == want
    assert compare(a, a2, qa) == (a > a2) - (a < a2)


# -------------------------------------------------- float conversions

@pytest.mark.parametrize("rounding, overflow", MODES, ids=MODE_IDS)
@FAST
@given(q=qformats(), xs=st.lists(st.floats(allow_nan=False, allow_infinity=False),
                                 min_size=1, max_size=8))
def test_from_float_matches_exact_oracle_scalar_and_array(rounding, overflow, q, xs):
    want = [oracle(Fraction(x), q, rounding, overflow) for x in xs]
    status = FixedStatus()
    assert [from_float(x, q, rounding, overflow) for x in xs] == [w for w, _ in want]
    got = from_float(np.array(xs), q, rounding, overflow, status)
    assert got.tolist() == [w for w, _ in want]
    assert status.by_op["from_float"] == sum(n for _, n in want)


def test_from_float_0_1_q1_31_half_up_gives_0x0ccccccd():
    assert from_float(0.1, Q31, Rounding.HALF_UP, SAT) == 0x0CCCCCCD
    assert from_float(-1e-300, Q31, Rounding.FLOOR, SAT) == -1
    assert from_float(-1e-300, Q31, Rounding.TOWARD_ZERO, SAT) == 0


@pytest.mark.parametrize("x", [math.nan, math.inf])
def test_from_float_non_finite_raises_value_error(x):
    with pytest.raises(ValueError, match="non-finite"):
        from_float(x, Q15, Rounding.FLOOR, SAT)
    with pytest.raises(ValueError, match="non-finite"):
        from_float(np.array([0.0, x]), Q15, Rounding.FLOOR, SAT)


@FAST
@given(fr=format_and_raws(max_word=53))
def test_to_float_of_53_bit_raw_is_exact(fr):
    q, (a,) = fr
    assert Fraction(to_float(a, q)) == value(a, q.frac)
    assert Fraction(float(to_float(arr([a]), q)[0])) == value(a, q.frac)


# --------------------------------------------------------- C3x op counts (dsp.formats.fixed_ops)

def test_mpy_ops_q1_15_squared_is_one_mpyi():
    assert mpy_ops(Q15, Q15) == {"MPYI": 1}
    assert mpy_ops(QFormat(24, 23), QFormat(8, 7)) == {"MPYI": 1}


def test_mpy_ops_q1_31_squared_is_sixteen_instructions():
    ops = mpy_ops(Q31, Q31)
    assert ops == {"AND": 2, "ASH": 4, "MPYI": 4, "LSH": 2, "ADDI": 2, "ADDC": 2}


def test_mpy_ops_24_by_24_needs_limbs_because_product_exceeds_32_bits():
    assert mpy_ops(QFormat(24, 23), QFormat(24, 23)) == mpy_ops(Q31, Q31)


def test_mpy_ops_q1_31_by_q1_15_is_nine_instructions():
    ops = mpy_ops(Q31, Q15)
    assert ops == {"AND": 1, "ASH": 3, "MPYI": 2, "LSH": 1, "ADDI": 1, "ADDC": 1}


def test_mpy_ops_counts_grow_with_word_length():
    totals = [sum(mpy_ops(QFormat(w, 0), QFormat(w, 0)).values()) for w in (16, 32, 48, 64)]
    assert totals == sorted(totals) and mpy_ops(QFormat(64, 0), QFormat(64, 0))["MPYI"] == 16


def _c3x_mpyi(x: int, y: int) -> int:
    """MPYI: sign-extend the 24 LSBs of each operand, keep 32 bits of the product."""
    sx = ((x & 0xFFFFFF) ^ 0x800000) - 0x800000
    sy = ((y & 0xFFFFFF) ^ 0x800000) - 0x800000
    return (sx * sy) & 0xFFFFFFFF


def _c3x_q31_product(a: int, b: int) -> tuple[int, dict]:
    """The mpy_ops(Q1.31, Q1.31) recipe on 32-bit registers, counting each instruction."""
    ops, m32 = {}, 0xFFFFFFFF

    def op(name, v):
        ops[name] = ops.get(name, 0) + 1
        return v & m32
    asr = lambda v, n: ((v ^ 0x80000000) - 0x80000000) >> n  # noqa: E731  ASH right
    a0, a1 = op("AND", a & 0xFFFF), op("ASH", asr(a, 16))
    b0, b1 = op("AND", b & 0xFFFF), op("ASH", asr(b, 16))
    lo, hi = op("MPYI", _c3x_mpyi(a0, b0)), op("MPYI", _c3x_mpyi(a1, b1))
    for mid in (op("MPYI", _c3x_mpyi(a1, b0)), op("MPYI", _c3x_mpyi(a0, b1))):
        part_lo, part_hi = op("LSH", mid << 16), op("ASH", asr(mid, 16))
        carry = (lo + part_lo) >> 32
        lo = op("ADDI", lo + part_lo)
        hi = op("ADDC", hi + part_hi + carry)
    full = (hi << 32) | lo
    return full - (1 << 64) if full >> 63 else full, ops


@FAST
@given(a=raws(Q31), b=raws(Q31))
def test_mpy_ops_q1_31_recipe_on_32_bit_registers_gives_exact_product(a, b):
    product, ops = _c3x_q31_product(a & 0xFFFFFFFF, b & 0xFFFFFFFF)
    assert product == a * b
    assert ops == mpy_ops(Q31, Q31)


@pytest.mark.parametrize("q, overflow, want", [
    (Q31, SAT, {"ADDI": 1}),
    (Q31, WRAP, {"ADDI": 1}),
    (Q15, SAT, {"ADDI": 1, "CMPI": 2, "LDIcond": 2}),
    (Q15, WRAP, {"ADDI": 1, "ASH": 2}),
    (Q3232, WRAP, {"ADDI": 1, "ADDC": 1}),
    (Q3232, SAT, {"ADDI": 1, "ADDC": 1, "ASH": 1, "XOR": 2, "LDIcond": 2}),
    (QFormat(40, 31), SAT, {"ADDI": 1, "ADDC": 1, "CMPI": 2, "LDIcond": 4}),
], ids=lambda v: str(v) if isinstance(v, QFormat) else None)
def test_add_ops_by_word_and_overflow_mode(q, overflow, want):
    assert add_ops(q, overflow) == want
    assert sub_ops(q, overflow) == {k.replace("ADDI", "SUBI").replace("ADDC", "SUBB"): v
                                    for k, v in want.items()}


def test_neg_and_compare_ops_by_word():
    assert neg_ops(Q31, SAT) == {"NEGI": 1}
    assert neg_ops(Q15, SAT) == {"NEGI": 1, "CMPI": 1, "LDIcond": 1}
    assert neg_ops(Q3232, WRAP) == {"NEGI": 1, "NEGB": 1}
    assert compare_ops(Q15) == {"CMPI": 1}
    assert compare_ops(Q3232) == {"SUBI": 1, "SUBB": 1, "OR": 1}


def test_quantize_ops_q2_62_to_q1_31_half_up_sat():
    # Q2.62 (hi:lo) -> + 2**30 (ADDI, ADDC) -> bits 31..62 (LSH, LSH, OR) -> SAT
    assert quantize_ops(64, 62, Q31, Rounding.HALF_UP, SAT) == {
        "ADDI": 1, "ADDC": 1, "LSH": 2, "OR": 1, "ASH": 1, "CMPI": 2, "LDIcond": 2}


def test_quantize_ops_q2_30_to_q1_15_floor_is_one_ash_plus_clamp():
    # Q2.30 -> ASH -15 -> Q17.15 in one register -> CMPI/LDIcond both bounds -> Q1.15
    assert quantize_ops(32, 30, Q15, Rounding.FLOOR, SAT) == {"ASH": 1, "CMPI": 2, "LDIcond": 2}
    assert quantize_ops(32, 30, Q15, Rounding.FLOOR, WRAP) == {"ASH": 3}


def test_mac_ops_q1_15_into_q2_30_is_mpyi_plus_addi():
    assert mac_ops(QFormat(32, 30), Q15, Q15, Rounding.FLOOR, SAT) == {"MPYI": 1, "ADDI": 1}


# ------------------------------------------- fxpmath 0.4.10 findings

fxp_0410 = pytest.mark.skipif(fxpmath.__version__ != "0.4.10",
                              reason="documents fxpmath 0.4.10 behaviour")


@fxp_0410
def test_fxpmath_trunc_rounds_toward_zero_like_fix_not_floor():
    vals = np.array([-2.5, -0.75, -0.25, 0.75])
    trunc = Fxp(vals, True, 8, 0, rounding="trunc").val.tolist()
    assert trunc == Fxp(vals, True, 8, 0, rounding="fix").val.tolist() == [-2, 0, 0, 0]
    assert Fxp(vals, True, 8, 0, rounding="floor").val.tolist() == [-3, -1, -1, 0]


@fxp_0410
def test_fxpmath_array_requant_of_64_bit_product_ignores_rounding_mode():
    rng = np.random.default_rng(1)
    ra, rb = rng.integers(-(1 << 31), 1 << 31, (2, 200))
    a, b = Fxp(None, True, 32, 31), Fxp(None, True, 32, 31)
    a.set_val(ra, raw=True)
    b.set_val(rb, raw=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        floor = Fxp(a * b, True, 32, 31, rounding="floor").val.astype(np.int64)
    ours = mul(ra, rb, Q31, Q31, Q31, Rounding.FLOOR, SAT)
    toward_zero = mul(ra, rb, Q31, Q31, Q31, Rounding.TOWARD_ZERO, SAT)
    assert np.array_equal(floor, toward_zero) and not np.array_equal(floor, ours)


# ---------------------------------------- per-variable formats (dsp.formats.fixed_arith.FixedArith)

def named_store_oracle(raw: int, work: QFormat, var: QFormat, rounding: Rounding):
    """A named store in exact rationals: working -> variable format (rounded, saturated) ->
    back to the working format (rounded, saturated); (register raw, saturations)."""
    word, n1 = oracle(value(raw, work.frac), var, rounding, SAT)
    back, n2 = oracle(value(word, var.frac), work, rounding, SAT)
    return back, n1 + n2


@pytest.mark.parametrize("rounding", list(Rounding), ids=[r.name for r in Rounding])
@FAST
@given(work=format_and_raws(max_word=64, n=3), var=qformats(32))
def test_named_store_matches_fraction_oracle_and_counts_per_variable(rounding, work, var):
    from dsp.formats.fixed_arith import FixedArith
    (q, raws_) = work
    ar = FixedArith(q, rounding=rounding, formats={"chain.svf.y1.0": var})
    want = [named_store_oracle(r, q, var, rounding) for r in raws_]
    got = [ar.store(r, "chain.svf.y1.0") for r in raws_]
    assert got == [w for w, _ in want]
    assert ar.var_overflows["chain.svf.y1.0"] == sum(n for _, n in want)
    assert ar.events["overflow"] == sum(n for _, n in want)
    batch = FixedArith(q, rounding=rounding, formats={"chain.svf.y1.0": var})
    assert batch.store(arr(raws_), "chain.svf.y1.0").tolist() == got   # the array path


@pytest.mark.parametrize("rounding", [Rounding.FLOOR, Rounding.TOWARD_ZERO, Rounding.HALF_EVEN,
                                      Rounding.HALF_UP], ids=lambda r: r.name)
@FAST
@given(work=format_and_raws(max_word=32, frac_slack=0), var=qformats(32, 0))
def test_named_store_narrowing_matches_fxpmath(rounding, work, var):
    from dsp.formats.fixed_arith import FixedArith
    (q, (raw,)) = work
    if not (0 <= var.frac <= q.frac < q.word and var.frac < var.word
            and var.int_bits <= q.int_bits):
        return  # fxpmath's exact domain, and a variable format the working one holds exactly
    word = fxp_requant(raw, q.word, q.frac, var, rounding, SAT)
    got = FixedArith(q, rounding=rounding, formats={"sonfin.x_s": var}).store(raw, "sonfin.x_s")
    assert got == word << (q.frac - var.frac)     # read back: an exact left shift


def test_named_store_lane_rows_take_their_own_formats_and_unknown_names_stay():
    from dsp.formats.fixed_arith import FixedArith
    work = QFormat(64, 40)
    ar = FixedArith(work, formats={"window.mean.omega01": QFormat(32, 20),
                                   "window.mean.xi1": QFormat(32, 31)})
    x = np.array([[300.123456789, -5000.0], [0.1234567891, 1.5]])
    raw = from_float(x, work, Rounding.HALF_UP, SAT)
    got = ar.store(raw, ("window.mean.omega01", "window.mean.xi1"))
    # row 0: Q12.20, 2**-20 grid; -5000 is below -2048, saturates to the minimum -2**11
    row0 = [round_exact(Fraction(v) * 2 ** 20, Rounding.HALF_UP) for v in (300.123456789,)]
    assert got[0, 0] == row0[0] << 20 and got[0, 1] == -(2 ** 11) << 40
    # row 1: Q1.31 holds [-1, 1): 1.5 saturates to 1 - 2**-31
    assert got[1, 0] == round_exact(value(int(raw[1, 0]), 40) * 2 ** 31, Rounding.HALF_UP) << 9
    assert got[1, 1] == ((1 << 31) - 1) << 9
    assert ar.var_overflows == {"window.mean.omega01": 1, "window.mean.xi1": 1}
    assert FixedArith(work, formats={}).store(raw, ("a", "b")).tolist() == raw.tolist()


def test_named_store_q24_40_to_q9_23_charges_the_shift_pair_by_hand():
    from dsp.formats.fixed_arith import FixedArith
    ar = FixedArith(QFormat(64, 40), formats={"orders.y1c1": QFormat(32, 23)})
    ar.store(5 << 40, "orders.y1c1")
    # to Q9.23 (17-bit right shift of the hi:lo pair, HALF_UP): ADDI/ADDC the half-LSB bias,
    # LSH lo right 17, LSH hi left 15, OR -> the word; 15 integer bits above Q9.23's sign:
    # ASH3 the source's top bits out, CMPI against both limits, LDIcond max/min.  STI.
    # Back to Q24.40 (17-bit left shift into a pair): LSH word left 17 -> lo, ASH right 15
    # -> hi (sign-extended); widening: no range check.
    assert dict(ar.counts) == {"ADDI": 1, "ADDC": 1, "LSH": 3, "OR": 1, "ASH": 2, "CMPI": 2,
                               "LDIcond": 2, "STI": 1}


@pytest.mark.parametrize("q", [QFormat(32, 31), QFormat(54, 20), QFormat(64, 40), QFormat(64, 0)],
                         ids=str)
def test_fixed_arith_huge_is_the_largest_exact_double_in_range(q):
    """const(huge) (the elementary routines' 1/0) must not count an overflow: huge is the
    largest multiple of 2**(word-54) lsb not above max_raw -- max_raw itself for word <= 54."""
    from dsp.formats.fixed_arith import FixedArith
    ar = FixedArith(q)
    raw = ar.const(ar.huge)
    drop = max(0, q.word - 54)
    assert raw == (q.max_raw >> drop) << drop and ar.events["overflow"] == 0
    assert Fraction(ar.huge) == value(raw, q.frac)


# ---- normalised words (a mantissa with its own exponent) --------------------------------------

@settings(max_examples=400, deadline=None)
@given(raw=st.lists(st.integers(-2**63, 2**63 - 1), min_size=1, max_size=20),
       mantissa=st.integers(2, 40),
       rounding=st.sampled_from([Rounding.HALF_UP, Rounding.FLOOR, Rounding.HALF_EVEN]))
def test_normalise_keeps_mantissa_bits_by_the_fraction_oracle(raw, mantissa, rounding):
    """Each value keeps its top ``mantissa`` bits (sign included): the oracle shifts by
    bit_length(|x| or ~x) - (mantissa - 1) with Python ints and rounds the exact Fraction by
    the same rule (quantize's oracle); a value rounded past the 64-bit top saturates."""
    from dsp.formats.fixed import Normalised, normalise
    q = QFormat(64, 40)
    st_ = FixedStatus()
    got = normalise(np.array(raw, dtype=np.int64), q, Normalised(mantissa), rounding, st_)
    over = 0
    for x, g in zip(raw, got):
        s = max((~x if x < 0 else x).bit_length() - (mantissa - 1), 0)
        want = _round_fraction(Fraction(x, 2**s), rounding) * 2**s
        if want > q.max_raw:
            want, over = q.max_raw, over + 1
        assert int(g) == want, (x, s)
        m = want >> s if want != q.max_raw else None
        assert m is None or -(2 ** (mantissa - 1)) <= m <= 2 ** (mantissa - 1)
    assert st_.overflows == over


def _round_fraction(f: Fraction, rounding: Rounding) -> int:
    fl = math.floor(f)
    rem = f - fl
    if rounding is Rounding.FLOOR:
        return fl
    if rounding is Rounding.HALF_UP:
        return fl + (rem >= Fraction(1, 2))
    return fl + (rem > Fraction(1, 2) or (rem == Fraction(1, 2) and fl % 2 == 1))
