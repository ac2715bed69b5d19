"""The simulator's arithmetic: integer results and flags against Python's unbounded ints with
the rules of SPRU031 ch. 13 written out here, and float operations against dsp.formats.c3x's
public functions called one by one (operand order, destination and flag merging are the ISS's;
the arithmetic itself is c3x's, tested in test_c3x.py).

ST bits: C 0x01, V 0x02, Z 0x04, N 0x08, UF 0x10, LV 0x20, LUF 0x40, OVM 0x80 (SPRU031 §3.1.7).
"""

import itertools
import random

import pytest

from dsp.formats import c3x

from iss_helpers import M32, TEXT, flags, run, signed

C, V, Z, N, UF, LV, LUF, OVM = 0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40, 0x80
EDGES = [0, 1, 2, 0x7FFFFFFF, 0x80000000, 0x80000001, 0xFFFFFFFF, 0xFFFFFFFE, 0x12345678,
         0x9ABCDEF0, 0x00FFFFFF, 0x00800000, 0x00400000]
PAIRS = list(itertools.product(EDGES, EDGES))
TOP = 0x5A_00000000          # bits 39-32 of R0: an integer operation leaves them


def _nz(r):
    return (Z if r == 0 else 0) | (N if r >> 31 else 0)


def add_rule(a, b, carry=0):
    """ADDI/ADDC: C = carry out of bit 31, V = the signed sum outside int32."""
    r = (a + b + carry) & M32
    v = not -2**31 <= signed(a) + signed(b) + carry < 2**31
    return r, _nz(r) | (C if a + b + carry > M32 else 0) | (V | LV if v else 0)


def sub_rule(a, b, borrow=0):
    """SUBI/CMPI/SUBB: a - b; C = borrow, V = the signed difference outside int32."""
    r = (a - b - borrow) & M32
    v = not -2**31 <= signed(a) - signed(b) - borrow < 2**31
    return r, _nz(r) | (C if a < b + borrow else 0) | (V | LV if v else 0)


def mpy_rule(a, b):
    """MPYI: 24 x 24-bit signed product, V when it does not fit 32 bits; C kept."""
    p = signed(a, 24) * signed(b, 24)
    return p & M32, _nz(p & M32) | (V | LV if not -2**31 <= p < 2**31 else 0)


def shift_rule(x, count, arithmetic):
    """LSH/ASH one bit at a time: C = the last bit out, 0 for count 0; V = 0."""
    n, c = signed(count, 7), 0
    for _ in range(abs(n)):
        if n > 0:
            c, x = x >> 31, (x << 1) & M32
        else:
            c, x = x & 1, (x >> 1) | (x & 0x80000000 if arithmetic else 0)
    return x, _nz(x) | c


class Rerun:
    """One assembled program, run again for each register setting."""

    def __init__(self, source):
        self.m, _, _ = run("start\n" + source, budget=0)     # a column-1 label: no dedent

    def __call__(self, budget=100, status="idle", **regs):
        self.m.pc = TEXT
        for name, value in regs.items():
            self.m[name] = value
        result = self.m.run(budget)
        assert result.status == status
        return self.m


INTEGER_CASES = {
    "ADDI R1, R0": lambda a, b, st: add_rule(a, b),
    "ADDC R1, R0": lambda a, b, st: add_rule(a, b, st & C),
    "SUBI R1, R0": lambda a, b, st: sub_rule(a, b),
    "SUBB R1, R0": lambda a, b, st: sub_rule(a, b, st & C),
    "SUBRI R1, R0": lambda a, b, st: sub_rule(b, a),
    "ADDI3 R1, R2, R0": lambda a, b, st: add_rule(a, b),
    "SUBI3 R1, R2, R0": lambda a, b, st: sub_rule(a, b),        # R2 - R1
    "MPYI R1, R0": lambda a, b, st: mpy_rule(a, b),
    "AND R1, R0": lambda a, b, st: (a & b, _nz(a & b)),
    "ANDN R1, R0": lambda a, b, st: (a & ~b & M32, _nz(a & ~b & M32)),
    "OR R1, R0": lambda a, b, st: (a | b, _nz(a | b)),
    "XOR3 R1, R2, R0": lambda a, b, st: (a ^ b, _nz(a ^ b)),
    "NOT R1, R0": lambda a, b, st: (~b & M32, _nz(~b & M32)),
    "NEGI R1, R0": lambda a, b, st: sub_rule(0, b),
    "LDI R1, R0": lambda a, b, st: (b, _nz(b)),
    "LSH R1, R0": lambda a, b, st: shift_rule(a, b, False),
    "ASH3 R1, R2, R0": lambda a, b, st: shift_rule(a, b, True),
}
MASK = {"MPYI": N | Z | V | UF, "AND": N | Z | V | UF, "ANDN": N | Z | V | UF,
        "OR": N | Z | V | UF, "XOR3": N | Z | V | UF, "NOT": N | Z | V | UF,
        "LDI": N | Z | V | UF}                 # the ones that keep C


@pytest.mark.parametrize("text", list(INTEGER_CASES))
def test_integer_results_and_flags(text):
    three = text.split()[0].endswith("3")
    prog = Rerun(f"    {text}\n    IDLE\n")
    rule = INTEGER_CASES[text]
    mask = MASK.get(text.split()[0], N | Z | V | C | UF)
    rng = random.Random(3)
    cases = PAIRS + [(rng.getrandbits(32), rng.getrandbits(32)) for _ in range(200)]
    if text.startswith(("LSH", "ASH")):
        cases = [(a, n & 0x7F) for a in EDGES for n in range(-40, 40)] + [(5, 0x1FF80)]
    for (a, b), st0 in itertools.product(cases, (UF | LUF, C | V)):
        regs = {"R0": TOP | a, "R1": b, "ST": st0}
        if three:
            regs = {"R0": TOP, "R1": b, "R2": a, "ST": st0}
        m = prog(**regs)
        r, want = rule(a, b, st0)
        assert m["R0"] == TOP | r, (text, hex(a), hex(b))
        assert flags(m) == (st0 & ~mask) | want, (text, hex(a), hex(b), hex(st0))


def test_compares_set_flags_only():
    prog = Rerun("    CMPI R1, R0\n    IDLE\n")
    for a, b in PAIRS:
        m = prog(R0=a, R1=b, ST=0)                 # flags of R0 - R1
        assert m["R0"] == a and flags(m) == sub_rule(a, b)[1]
    prog = Rerun("    TSTB3 R1, R0\n    IDLE\n")
    for a, b in PAIRS:
        m = prog(R0=a, R1=b, ST=C)
        assert flags(m) == C | _nz(a & b)


def test_absi_and_overflow_mode():
    absi = Rerun("    ABSI R1, R0\n    IDLE\n")
    for b in EDGES:
        m = absi(R0=0, R1=b, ST=C)
        r = abs(signed(b)) & M32
        assert m["R0"] == r
        assert flags(m) == C | _nz(r) | (V | LV if b == 0x80000000 else 0)
    # OVM: an overflowing ADDI saturates toward the true sum's sign (SPRU031 §3.1.7)
    add = Rerun("    ADDI R1, R0\n    IDLE\n")
    assert add(R0=0x7FFFFFFF, R1=1, ST=OVM)["R0"] == 0x7FFFFFFF
    assert add(R0=0x80000000, R1=0xFFFFFFFF, ST=OVM)["R0"] == 0x80000000
    assert add(R0=5, R1=6, ST=OVM)["R0"] == 11


def test_flags_follow_only_extended_register_destinations():
    prog = Rerun("    SUBI R1, AR0\n    LDI 0, IR0\n    IDLE\n")
    m = prog(AR0=5, R1=5, ST=N)
    assert m["AR0"] == 0 and m["IR0"] == 0 and flags(m) == N


def test_immediates_sign_and_zero_extend():
    m, _, _ = run("""
    start
        LDI -2, R0
        OR 0xFFFF, R1
        ADDI -1, R2
        IDLE
    """)
    assert m["R0"] & M32 == 0xFFFFFFFE
    assert m["R1"] & M32 == 0x0000FFFF
    assert m["R2"] & M32 == 0xFFFFFFFF


# ---- floating point -------------------------------------------------------------------------

def _images(seed, count):
    rng = random.Random(seed)
    out = [c3x.ZERO, c3x.SAT_POS, c3x.SAT_NEG, c3x.ldf(c3x.encode(1.0)), c3x.ldf(c3x.encode(-1.0))]
    while len(out) < count:
        e = rng.choice([rng.randrange(-128, 128), rng.randrange(-3, 4), 127, -127])
        out.append((e & 0xFF) << 32 | rng.getrandbits(32))
    return out


FLOAT_BINARY = {
    "ADDF R1, R0": lambda a, b: c3x.addf(a, b, with_flags=True),
    "SUBF R1, R0": lambda a, b: c3x.subf(a, b, with_flags=True),
    "SUBRF R1, R0": lambda a, b: c3x.subf(b, a, with_flags=True),
    "MPYF R1, R0": lambda a, b: c3x.mpyf(a, b, with_flags=True),
    "SUBF3 R1, R2, R0": lambda a, b: c3x.subf(a, b, with_flags=True),      # R2 - R1
    "MPYF3 R1, R2, R0": lambda a, b: c3x.mpyf(a, b, with_flags=True),
}
FLOAT_UNARY = {
    "NEGF R1, R0": lambda b: c3x.negf(b, with_flags=True),
    "ABSF R1, R0": lambda b: c3x.absf(b, with_flags=True),
    "RND R1, R0": lambda b: c3x.rnd(b, with_flags=True),
    "NORM R1, R0": lambda b: c3x.norm(b, with_flags=True),
    "LDF R1, R0": lambda b: (b, Z if b >> 32 == 0x80 else N if b >> 31 & 1 else 0),
}


def _merge(st0, st, keep_z=False):
    """ST after a float operation: C, LV, LUF kept, LV/LUF ORed (docs/arithmetic-c3x.md)."""
    keep = C | LV | LUF | (Z if keep_z else 0)
    return (st0 & keep) | (st & ~(Z if keep_z else 0))


@pytest.mark.parametrize("text", list(FLOAT_BINARY) + list(FLOAT_UNARY))
def test_float_operations_route_operands_and_flags(text):
    prog = Rerun(f"    {text}\n    IDLE\n")
    three = text.split()[0].endswith("3")
    images = _images(len(text), 40)
    for a, b in itertools.product(images, images[:20]):
        st0 = C | LUF
        m = prog(R0=a, R1=b, R2=a, ST=st0) if three else prog(R0=a, R1=b, ST=st0)
        if text in FLOAT_BINARY:
            r, st = FLOAT_BINARY[text](a, b)
        else:
            r, st = FLOAT_UNARY[text](b)
        assert m["R0"] == int(r), (text, hex(a), hex(b))
        assert flags(m) == _merge(st0, int(st), keep_z=text.startswith("RND")), text


def test_cmpf_fix_float_and_memory_operands():
    prog = Rerun("""\
        CMPF R1, R0
        FIX R0, R3
        FLOAT R3, R4
        IDLE
    """)
    for a, b in itertools.product(_images(7, 30), _images(8, 10)):
        m = prog(R0=a, R1=b, R3=TOP, ST=0, budget=1, status="budget")
        assert m["R0"] == a and flags(m) == c3x.cmpf(a, b)
        m = prog(R0=a, R3=TOP, ST=0)
        i = int(c3x.fix(a))
        assert m["R3"] == TOP | (i & M32)            # FIX leaves bits 39-32 [TI 13-99]
        r, st = c3x.float_(i, with_flags=True)
        assert m["R4"] == int(r) and m["ST"] & (N | Z | V | UF) == int(st) & (N | Z | V | UF)


def test_ldf_stf_truncate_through_memory():
    words = [c3x.encode(x) for x in (0.1, -3.75, 1e30, -1e-30, 0.0)]
    m, result, prog = run("""
        .data
    src .float 0.1, -3.75, 1e30, -1e-30, 0.0
    dst .space 5
    one .float 1.0
        .text
        LDP @src
        LDF @one, R1
        LDI @ptr, AR0
        LDI @ptr2, AR1
        RPTB end
        LDF *AR0++, R0
        MPYF R1, R0
    end STF R0, *AR1++
        IDLE
        .data
    ptr  .word src
    ptr2 .word dst
    """, regs={"RC": 4})
    assert result.status == "idle"
    for k, w in enumerate(words):
        expect = c3x.stf(c3x.mpyf(c3x.ldf(w), c3x.ldf(c3x.encode(1.0))))
        assert m.read(prog.symbols["dst"] + k) == expect
