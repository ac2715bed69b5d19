"""The simulator's control flow, parallel words, stack, API and diagnostics, a FIR against
dsp.formats.c3x's functions called one by one, and planted faults the checks catch.

Expected values come from the rules of SPRU031 (ch. 6, §7.1-7.3, ch. 13) worked out here, never
from the simulator's code.
"""

import random

import pytest

from dsp.formats import c3x
from firmware_model.asm import assemble
from firmware_model.iss import (
    DecodeError,
    Machine,
    SimulationError,
    addressing,
    alu,
    conditions,
    core,
    decode_program,
    decode_word,
)

from iss_helpers import M32, RAM0, RAM1, TEXT, flags, run, signed

C, V, Z, N, UF, LV, LUF, RM = 0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40, 0x100
STACK = RAM1 + 0x80


def fimg(x):
    """Register image of the single nearest to x (what LDF of a .float word gives)."""
    return int(c3x.ldf(c3x.encode(x)))


# ---- FIR: RPTS + MPYF3 || ADDF3 over a circular buffer (c3x.md §8) ---------------------------

COEF = [0.125, -0.3, 0.71, 1.9, -2.25, 0.05, 0.333, -1.0]
XS = [0.5, 1.25, -0.75, 3.1, -0.2, 2.0, 0.9, -1.6]
FIR = f"""
    start
        LDP @pcoef
        LDI @pcoef, AR0
        LDI @pbuf, AR1
        LDI 8, BK
        MPYF3 *AR0++, *AR1++%, R0
        LDF 0, R2
        RPTS 6
        MPYF3 *AR0++, *AR1++%, R0
     || ADDF3 R0, R2, R2
        ADDF R0, R2
        STF R2, @result
        IDLE
        .data
    pcoef  .word coef
    pbuf   .word xbuf + 3
    result .word 0
    coef   .float {", ".join(map(str, COEF))}
        .sect "ram1"
    xbuf   .float {", ".join(map(str, XS))}
"""


def test_fir_matches_the_multiply_add_sequence():
    m, result, prog = run(FIR)
    c, x = [fimg(v) for v in COEF], [fimg(v) for v in XS]
    order = [3, 4, 5, 6, 7, 0, 1, 2]            # BK = 8 from index 3, by hand
    r0, r2 = c3x.mpyf(c[0], x[order[0]]), c3x.ZERO
    for k in range(1, 8):                       # the pair reads R0 and R2 before writing
        r0, r2 = c3x.mpyf(c[k], x[order[k]]), c3x.addf(r2, r0)
    r2 = c3x.addf(r2, r0)
    assert result[:2] == ("idle", 17) and m.instructions == 17
    assert m["R2"] == int(r2) and m.read(prog.symbols["result"]) == int(c3x.stf(r2))
    assert m["AR1"] == prog.symbols["xbuf"] + 3            # 8 steps round an 8-word buffer
    assert not m["ST"] & RM                                 # the repeat is over
    assert abs(m.float("R2") - sum(a * b for a, b in zip(COEF, [XS[i] for i in order]))) < 1e-5


# ---- branches, loops, calls ------------------------------------------------------------------

def test_delayed_branch_runs_exactly_three_slots():
    m, result, _ = run("""
    start
        BD target
        ADDI 1, R0
        ADDI 2, R0
        ADDI 4, R0
        ADDI 8, R0
    target IDLE
    """)
    assert m["R0"] == 7 and result.instructions == 5
    m, result, _ = run("""
    start
        LDI 0, R1
        BNZD target
        ADDI 1, R0
        ADDI 2, R0
        ADDI 4, R0
        ADDI 8, R0
    target IDLE
    """)
    assert m["R0"] == 15 and result.instructions == 7          # not taken: falls through


def test_dbcond_loop_counts_down_24_bits():
    m, result, _ = run("""
    start
        LDI 4, AR1
    loop ADDI 1, R0
        DBU AR1, loop
        IDLE
    """)
    assert m["R0"] == 5 and m["AR1"] == 0x00FFFFFF            # AR1 + 1 passes [TI 13-95]
    m, _, _ = run("""
    start
    loop SUBI 1, R5
        DBNZ AR1, loop
        IDLE
    """, regs={"R5": 3, "AR1": 0x5A000009})
    assert m["R5"] & M32 == 0 and m["AR1"] == 0x5A000006        # stopped by Z, MSBs kept
    m, _, _ = run("""
    start
    loop ADDI 1, R0
        DBUD AR2, loop
        ADDI 1, R1
        ADDI 1, R1
        ADDI 1, R1
        IDLE
    """, regs={"AR2": 0x5A000002})
    assert m["R0"] == 3 and m["R1"] == 9 and m["AR2"] == 0x5AFFFFFF


def test_call_and_conditional_call_and_return():
    m, result, prog = run("""
    start
        LDI 5, R0
        CALL double
        ADDI 1, R0
        CALLNZ double
    back CALLZ double
        IDLE
    double
        ADDI R0, R0
        RETSU
    """, regs={"SP": STACK})
    assert m["R0"] == 22 and m["SP"] == STACK
    assert m.read(STACK + 1) == prog.symbols["back"]           # the last return address
    assert result.instructions == 1 + 3 + 1 + 3 + 1 + 1


def test_retscond_not_taken_and_reti_sets_gie():
    m, _, _ = run("""
    start
        CALL sub
        IDLE
    sub LDI 0, R0
        RETSNZ
        LDI 3, R1
        RETIU
    """, regs={"SP": STACK})
    assert m["R1"] == 3 and m["SP"] == STACK and m["ST"] & 0x2000


def test_rptb_repeats_rc_plus_one_times():
    m, result, _ = run("""
    start
        LDI 3, RC
        RPTB end
        ADDI 1, R0
    end ADDI 2, R1
        ADDI 1, R7
        IDLE
    """)
    assert (m["R0"], m["R1"], m["R7"]) == (4, 8, 1)
    assert result.instructions == 2 + 4 * 2 + 2 and not m["ST"] & RM


def test_rpts_counts_from_register_and_immediate():
    m, result, _ = run("""
    start
        RPTS 4
        ADDI 1, R0
        LDI 2, R3
        RPTS R3
        ADDI 1, R1
        IDLE
    """)
    assert (m["R0"], m["R1"]) == (5, 3) and result.instructions == 1 + 5 + 1 + 1 + 3 + 1


def test_budget_stops_and_resumes():
    source = """
    start
    loop ADDI 1, R0
        BR loop
    """
    m, result, _ = run(source, budget=101)
    assert result[:2] == ("budget", 101) and m["R0"] == 51
    assert m.run(99)[:2] == ("budget", 99) and m["R0"] == 100 and m.instructions == 200


def test_branch_to_self_halts():
    m, result, prog = run("""
    start
        LDI 1, R0
    here B here
    """)
    assert result[:2] == ("branch-to-self", 2) and m.pc == prog.symbols["here"]


def test_branch_through_register():
    m, _, prog = run("""
    start
        LDI @ptr, R4
        BU R4
        LDI 1, R0
    far IDLE
        .data
    ptr .word far
    """, regs={"DP": RAM0 >> 16})
    assert m["R0"] == 0 and m.pc == prog.symbols["far"] + 1


# ---- conditions: every code over every ST, against TI's condition table ------------------------

TABLE = {"U": "1", "LO": "c", "LS": "c or z", "HI": "not (c or z)", "HS": "not c", "EQ": "z",
         "NE": "not z", "LT": "n", "LE": "n or z", "GT": "not (n or z)", "GE": "not n",
         "NV": "not v", "V": "v", "NUF": "not uf", "UF": "uf", "NLV": "not lv", "LV": "lv",
         "NLUF": "not luf", "LUF": "luf", "ZUF": "z or uf"}     # SPRU031 Table 13-12


def check_conditions(**machine):
    for cond, rule in TABLE.items():
        m, _, _ = run(f"start\n    B{cond} yes\n    IDLE\nyes LDI 1, R0\n    IDLE\n",
                      budget=0, **machine)
        for st in range(128):
            m.pc, m["ST"], m["R0"] = TEXT, st, 0
            m.run(10)
            flags = dict(zip(("c", "v", "z", "n", "uf", "lv", "luf"),
                             (st >> k & 1 for k in range(7))))
            assert m["R0"] == bool(eval(rule, {}, flags)), (cond, hex(st))


def test_conditions():
    check_conditions()


@pytest.mark.parametrize("r0", [3, 5, 7, -9])
def test_conditional_loads_leave_flags(r0):
    m, _, _ = run("""
    start
        CMPI 5, R0
        LDIGT 1, R1
        LDILE 2, R2
        LDFEQ 3.0, R3
        LDIU 0, R4
        IDLE
    """, regs={"R0": r0 & M32, "R3": fimg(1.0)})
    st = m["ST"]
    assert m["R1"] == (1 if r0 > 5 else 0) and m["R2"] == (2 if r0 <= 5 else 0)
    assert m["R3"] == (fimg(3.0) if r0 == 5 else fimg(1.0))
    assert st & (N | Z) == (Z if r0 == 5 else N if r0 < 5 else 0)   # CMPI's, not LDIU 0's


# ---- parallel words: all sources read before any result is written (§13.4) --------------------

def _par(source, **regs):
    m, _, _ = run(source, budget=0)
    for a in range(8):
        m.write(RAM0 + a, c3x.encode(1.5 + a))
    for name, value in {"AR0": RAM0, "AR1": RAM0 + 4, **regs}.items():
        m[name] = value
    assert m.run(10).status == "idle"
    return m


def test_ldf_stf_and_double_stores_and_loads():
    m = _par("start\n    LDF *AR0, R1\n || STF R1, *AR1\n    IDLE\n", R1=fimg(-7.0))
    assert m["R1"] == fimg(1.5) and m.read(RAM0 + 4) == c3x.encode(-7.0)
    m = _par("start\n    STF R2, *AR0++\n || STF R3, *AR1++\n    IDLE\n",
             R2=fimg(2.5), R3=fimg(-0.5))
    assert (m.read(RAM0), m.read(RAM0 + 4)) == (c3x.encode(2.5), c3x.encode(-0.5))
    assert (m["AR0"], m["AR1"]) == (RAM0 + 1, RAM0 + 5)
    m = _par("start\n    LDF *AR0, R2\n || LDF *AR1, R3\n    IDLE\n")
    assert (m["R2"], m["R3"]) == (fimg(1.5), fimg(5.5))
    m = _par("start\n    LDI *AR0, R2\n || LDI *AR1, R3\n    IDLE\n", R2=0x5A_00000000)
    assert m["R2"] == 0x5A_00000000 | c3x.encode(1.5)


def test_operation_with_store_uses_the_old_register():
    a, r1 = fimg(1.5), fimg(0.75)
    m = _par("start\n    ADDF3 R1, *AR0, R2\n || STF R2, *AR1\n    IDLE\n",
             R1=r1, R2=fimg(9.0))
    assert m["R2"] == int(c3x.addf(a, r1)) and m.read(RAM0 + 4) == c3x.encode(9.0)
    m = _par("start\n    SUBF3 R1, *AR0, R2\n || STF R2, *AR1\n    IDLE\n", R1=r1)
    assert m["R2"] == int(c3x.subf(a, r1))                     # *AR0 - R1
    m = _par("start\n    MPYF3 *AR0, R1, R2\n || STF R1, *AR1\n    IDLE\n", R1=r1)
    assert m["R2"] == int(c3x.mpyf(a, r1)) and m.read(RAM0 + 4) == int(c3x.stf(r1))


def test_multiply_with_add_or_subtract():
    x, y = fimg(1.5), fimg(2.5)
    m = _par("""
    start
        MPYF3 *AR0, *AR1, R0
     || SUBF3 R5, R4, R2
        IDLE
    """, R4=fimg(10.0), R5=fimg(20.0))
    r2, st = c3x.subf(fimg(10.0), fimg(20.0), with_flags=True)
    assert m["R0"] == int(c3x.mpyf(x, fimg(5.5))) and m["R2"] == int(r2)
    assert m["ST"] & (N | Z | V | UF) == int(st)               # the add/sub half's flags
    m = _par("""
    start
        MPYF3 R6, *AR0, R1
     || ADDF3 *AR1, R7, R3
        IDLE
    """, R6=fimg(-3.0), R7=y)
    assert m["R1"] == int(c3x.mpyf(fimg(-3.0), x)) and m["R3"] == int(c3x.addf(fimg(5.5), y))
    assert not m["ST"] & N                                     # the sum is positive
    m = _par("""
    start
        MPYI3 R6, R7, R0
     || SUBI3 *AR0, *AR1, R2
        IDLE
    """, R6=6, R7=(-7) & M32)
    assert signed(m["R0"]) == -42
    assert m["R2"] == (c3x.encode(5.5) - c3x.encode(1.5)) & M32      # *AR1 - *AR0


# ---- stack -----------------------------------------------------------------------------------

def test_push_pushf_pop_popf_save_all_40_bits():
    v = 0x03_12345678
    m, _, _ = run("""
    start
        PUSH R0
        PUSHF R0
        PUSH ST
        LDI 0, R0
        POP ST
        POPF R1
        POP R1
        IDLE
    """, regs={"R0": v, "SP": STACK, "ST": C | LUF})
    assert m["R1"] == v and m["SP"] == STACK and flags(m) == C | LUF
    assert m.read(STACK + 1) == v & M32 and m.read(STACK + 2) == int(c3x.stf(v))


# ---- API and diagnostics ---------------------------------------------------------------------

def test_registers_by_name_and_memory_by_address():
    m = Machine()
    m["r3"] = fimg(2.0)
    m["AR0"] = -1
    m.write(RAM0, 0x1234)
    assert m["R3"] == fimg(2.0) and m.float("R3") == 2.0 and m["AR0"] == M32
    assert m.read(RAM0) == 0x1234
    with pytest.raises(KeyError):
        m.read(0x810100)                    # IOSTRB beyond the device page: not backed


def test_unknown_and_unsupported_words_are_named():
    with pytest.raises(DecodeError, match=r"0x000123: word 0xFFFFFFFF is not an instruction"):
        decode_word(0xFFFFFFFF, 0x123)
    lde = assemble("    LDE R0, R1\n").image()[0]
    with pytest.raises(DecodeError, match=r"0x000000: word .*\(LDE R0, R1\): LDE is not exec"):
        decode_word(lde, 0)
    with pytest.raises(DecodeError, match="0x000401"):
        decode_program({0x400: 0x0C800000, 0x401: lde}, strict=True)     # IDLE, LDE
    m, result, _ = run("start\n    LDI 1, R0\n    .word 0xFFFFFFFF\n", budget=0)
    with pytest.raises(SimulationError, match="0x000401: word 0xFFFFFFFF"):
        m.run(10)


def test_memory_fault_and_missing_code_stop_the_run():
    with pytest.raises(SimulationError, match="0x000401: access to 0x810100"):
        run("start\n    LDP @0x810100\n    LDI @0x810100, R0\n    IDLE\n")
    with pytest.raises(SimulationError, match="0x002000: no program word"):
        run("start\n    BR 0x2000\n")


# ---- planted faults: the checks above fail when the simulator is wrong -------------------------

def check_circular(**machine):
    m, _, _ = run("""
    start
        RPTB end
        LDI *AR0++%, R1
    end STI R1, *AR1++
        IDLE
    """, budget=0, **machine)
    for k in range(6):
        m.write(RAM0 + 8 + k, 100 + k)
    m["AR0"], m["AR1"], m["BK"], m["RC"] = RAM0 + 8 + 4, RAM1, 6, 7
    m.run(100)
    assert [m.read(RAM1 + k) for k in range(8)] == [104, 105, 100, 101, 102, 103, 104, 105]


def check_carry(**machine):
    prog = "start\n    ADDI R1, R0\n    IDLE\n"
    m, _, _ = run(prog, regs={"R0": M32, "R1": 1}, **machine)
    assert m["R0"] == 0 and flags(m) == C | Z
    m, _, _ = run(prog, regs={"R0": 0x7FFFFFFF, "R1": 1}, **machine)
    assert m["R0"] == 0x80000000 and flags(m) == N | V | LV


def test_planted_faults_are_caught(monkeypatch):
    python_loop = {"loop": core.run_table.py_func}     # module names looked up at run time
    check_circular(**python_loop)
    check_carry(**python_loop)

    def no_wrap(mode, arn, disp, regs):                # circular steps taken as linear ones
        linear = mode - 2 if mode & 7 in (6, 7) else mode
        return addressing.effective_address(linear, arn, disp, regs)

    def carry_lost(op, a, b, st):                      # ADDI forgets its carry
        r, fl = alu.alu(op, a, b, st)
        return r, fl & ~C

    for name, fault, check in (("effective_address", no_wrap, check_circular),
                               ("alu", carry_lost, check_carry)):
        with monkeypatch.context() as mp:
            mp.setattr(core, name, fault)
            with pytest.raises(AssertionError):
                check(**python_loop)
    with monkeypatch.context() as mp:                  # LO read as HS (C clear)
        mp.setitem(conditions.CONDITION_RULES, "LO", conditions.CONDITION_RULES["HS"])
        with pytest.raises(AssertionError, match="LO"):
            check_conditions()


def test_random_words_decode_or_are_refused_and_run_safely():
    """Any 32-bit word either decodes or raises DecodeError naming it; a decoded one runs one
    step from a random state without crashing (a memory fault is a SimulationError)."""
    rng = random.Random(11)
    decoded = 0
    for _ in range(1500):
        w = rng.getrandbits(32)
        try:
            decode_word(w, 0x400)
        except DecodeError as e:
            assert f"0x{w:08X}" in str(e)
            continue
        decoded += 1
        m = Machine()
        m.load({0x400: w, 0x401: 0x0C800000})              # the word, then IDLE
        for k in range(28):
            m.regs[k] = rng.choice([RAM0 + rng.randrange(256), rng.getrandbits(32)])
        m["SP"] = STACK
        try:
            m.run(2)
        except SimulationError as e:
            assert "0x" in str(e)
    assert decoded > 250
