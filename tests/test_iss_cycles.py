"""The simulator's cycle model (firmware_model/iss/pipeline.py, docs/iss.md "Cycles").

Every expected count is worked out here by hand from the rules (docs/iss.md "Cycles",
docs/reference/c3x.md §7-8), word by word in the comments: base 1 a word, 4 a standard branch /
call / return / RPTS / RPTB, 5 CALLcond, 1 a delayed branch; a register group written in
execute stalls a decode use by the next word 2 cycles, by the one after 1; each on-chip RAM
block serves 2 accesses a cycle, the external bus one of 1 + w cycles (a write 2 + w); the
fetch is an access unless it hits the cache or repeats an RPTS word. No number is taken from
firmware_model/cycles.py.
"""

import pytest

from firmware_model.iss import core, pipeline
from firmware_model.iss import layout as L
from firmware_model.memmap import c32_map

from iss_helpers import RAM0, RAM1, TEXT, run

ON_CHIP = {".text": RAM0, ".data": RAM0 + 0x80, "ram1": RAM1}      # code in RAM0
CE, CF = 0x800, 0x400
BUF0, BUF1 = RAM0 + 0x80, RAM1 + 0x40        # data words in RAM0 / RAM1
EXT = 0x8000                                  # a data word in STRB0


def cycles(source, **kw):
    m, result, prog = run(source, **kw)
    assert result.status in ("idle", "branch-to-self")
    assert m.cycles == result.cycles
    return m, result, prog


# ---- one word, one cycle ---------------------------------------------------------------------

def test_straight_line_on_chip_is_one_cycle_a_word():
    m, result, prog = cycles("""
    start
        LDI 5, R0
        ADDI 1, R0
        MPYI R0, R0
        LDF 2.5, R1
        NOP
        IDLE
    """, bases=ON_CHIP)
    # six words from RAM0, each one fetch and no operand: 6 x 1
    assert (result.instructions, result.cycles) == (6, 6)
    assert m.profile() == {RAM0 + i: 1 for i in range(6)}
    assert m.cycles_in(RAM0 + 1, RAM0 + 3) == 3


def test_cycle_model_can_be_left_off():
    m, result, _ = run("start\n    LDI 5, R0\n    IDLE\n", cycles=False)
    assert result == ("idle", 2, 0) and m.cycles == 0 and m.profile() == {}


# ---- branches --------------------------------------------------------------------------------

def test_standard_against_delayed_loop():
    # standard: 5 passes of ADDI (1) + DB (4); DB taken while AR0 - 1 >= 0: 4 -> 3, 2, 1, 0
    # taken, -1 falls through; then IDLE (1): 5 x 5 + 1 = 26
    m, result, _ = cycles("""
    start
    loop ADDI 1, R0
        DBU AR0, loop
        IDLE
    """, regs={"AR0": 4})
    assert m["R0"] == 5 and (result.instructions, result.cycles) == (11, 26)
    # delayed: DBD (1) and its 3 slots (1 each) run every pass: 5 x 4, then IDLE: 21
    m, result, _ = cycles("""
    start
    loop DBUD AR0, loop
        ADDI 1, R0
        NOP
        NOP
        IDLE
    """, regs={"AR0": 4})
    assert m["R0"] == 5 and (result.instructions, result.cycles) == (21, 21)


def test_branch_taken_and_not_taken_call_and_return():
    # BZ not taken still flushes (model choice: TI's page gives 4 with no other case): 4;
    # BR taken 4; CALL 4 (its push to RAM1: 1 access); RETS 4; IDLE 1 = 17
    m, result, _ = cycles("""
    start
        BZ far
        BR next
        NOP
    next CALL sub
        IDLE
    sub RETS
    far IDLE
    """, regs={"SP": RAM1, "ST": 0})
    assert result.instructions == 5 and result.cycles == 4 + 4 + 4 + 4 + 1
    assert m["SP"] == RAM1


def test_callcond_costs_five():
    # CALLNZ taken (Z clear at reset): 5; RETS 4; IDLE 1
    _, result, _ = cycles("start\n    CALLNZ sub\n    IDLE\nsub RETS\n", regs={"SP": RAM1})
    assert result.cycles == 5 + 4 + 1


# ---- repeats (SPRU031 §7.1) ------------------------------------------------------------------

def test_rpts_sets_up_once_then_one_cycle_a_trip():
    # RPTS 9 (4) sets RC = 9: the word runs RC + 1 = 10 times at 1 each; IDLE 1: 15
    m, result, _ = cycles("start\n    RPTS 9\n    ADDI 1, R0\n    IDLE\n")
    assert m["R0"] == 10 and (result.instructions, result.cycles) == (12, 4 + 10 + 1)


def test_rpts_fetches_its_word_once_but_rptb_every_trip():
    slow = {"regions": c32_map(strb0_wait=2)}     # every external fetch: 1 + 2 = 3 cycles
    # RPTS: 4 + 2 wait states; the first trip's fetch 3, the other 9 trips not fetched: 9;
    # IDLE fetched: 3.  6 + 3 + 9 + 3 = 21
    _, result, _ = cycles("start\n    RPTS 9\n    ADDI 1, R0\n    IDLE\n", **slow)
    assert result.cycles == 6 + 3 + 9 + 3
    # RPTB of the same one word (RC = 9 first): LDI 3; RPTB 4 + 2; 10 trips fetched, 3 each;
    # IDLE 3: 3 + 6 + 30 + 3 = 42
    _, result, _ = cycles("""
    start
        LDI 9, RC
        RPTB end
    end ADDI 1, R0
        IDLE
    """, **slow)
    assert result.cycles == 3 + 6 + 30 + 3


def test_rptb_has_no_overhead_per_trip():
    # LDI 1; RPTB 4; 4 trips of 2 words, 1 each: 8; IDLE 1: 14
    m, result, _ = cycles("""
    start
        LDI 3, RC
        RPTB end
        ADDI 1, R0
    end ADDI 2, R1
        IDLE
    """)
    assert (m["R0"], m["R1"]) == (4, 8) and result.cycles == 1 + 4 + 8 + 1


# ---- register-group interlocks (SPRU031 §8.2.2) ----------------------------------------------

@pytest.mark.parametrize("between, wait", [(0, 2), (1, 1), (2, 0)])
def test_ar_written_then_used_for_addressing(between, wait):
    # LDI R1, AR0 writes AR0 in execute; LDI *AR0 decodes 3 cycles after it at the earliest:
    # next in line it waits 2, after one NOP 1 (the NOP fills a cycle), after two NOPs 0.
    # The total is 5 every time: 1 + between x 1 + (wait + 1) + 1 for IDLE
    m, result, _ = cycles("start\n    LDI R1, AR0\n" + "    NOP\n" * between
                          + "    LDI *AR0, R0\n    IDLE\n", regs={"R1": BUF0})
    assert result.cycles == 5 and m.profile()[TEXT + 1 + between] == 1 + wait


def test_group_not_register_and_no_stall_from_address_updates():
    # IR0 is in AR0's group: written, then *AR1++(IR0) stalls 2: 1 + 3 + 1
    _, result, _ = cycles("start\n    LDI 1, IR0\n    LDI *AR1++(IR0), R0\n    IDLE\n",
                          regs={"AR1": BUF0})
    assert result.cycles == 5
    # LDI into R0 (no group) stalls nothing: 3 x 1
    _, result, _ = cycles("start\n    LDI R1, R0\n    LDI *AR0, R2\n    IDLE\n",
                          regs={"AR0": BUF0})
    assert result.cycles == 3
    # *AR0++ updates AR0 in decode: the next *AR0 does not wait: 3 x 1
    _, result, _ = cycles("start\n    LDI *AR0++, R0\n    LDI *AR0, R1\n    IDLE\n",
                          regs={"AR0": BUF0})
    assert result.cycles == 3


def test_dp_and_sp_groups():
    # LDP then a direct read: DP written in execute, used in decode: 1 + 3 + 1
    _, result, _ = cycles("start\n    LDP @0x87FE80\n    LDI @0x87FE80, R0\n    IDLE\n")
    assert result.cycles == 5
    # SP loaded, then PUSH: 1 + 3 + 1; PUSH then POP: SP updated in decode, no stall
    _, result, _ = cycles("start\n    LDI R1, SP\n    PUSH R0\n    POP R2\n    IDLE\n",
                          regs={"R1": RAM1})
    assert result.cycles == 1 + 3 + 1 + 1
    # an AR write does not stall a DP user: 3 x 1
    _, result, _ = cycles("start\n    LDI R1, AR0\n    LDI @0x87FE80, R0\n    IDLE\n",
                          regs={"DP": 0x87})
    assert result.cycles == 3


# ---- memory: blocks, the bus, wait states, the cache -----------------------------------------

def test_two_reads_from_the_fetch_block_stall_one_cycle():
    src = "start\n    ADDF3 *AR0, *AR1, R0\n    IDLE\n"
    # code in RAM0, both operands in RAM0: 3 accesses to a 2-a-cycle block: 2 cycles; IDLE 1
    m, result, _ = cycles(src, bases=ON_CHIP, regs={"AR0": BUF0, "AR1": BUF0 + 1})
    assert result.cycles == 3 and m.profile()[RAM0] == 2
    # one operand in RAM1: 2 accesses to RAM0, 1 to RAM1: 1 cycle
    _, result, _ = cycles(src, bases=ON_CHIP, regs={"AR0": BUF0, "AR1": BUF1})
    assert result.cycles == 2
    # code outside both blocks (STRB0, 0 wait states), both operands in RAM0: 1 cycle
    _, result, _ = cycles(src, regs={"AR0": BUF0, "AR1": BUF0 + 1})
    assert result.cycles == 2


def test_external_data_pays_its_wait_states():
    slow = c32_map(strb0_wait=2)
    # code in RAM0; LDI from STRB0: the bus busy 1 + 2 = 3 cycles; IDLE 1
    _, result, _ = cycles("start\n    LDI *AR0, R0\n    IDLE\n", bases=ON_CHIP,
                          regions=slow, regs={"AR0": EXT})
    assert result.cycles == 3 + 1
    # a store: 2 + 2 = 4 cycles
    _, result, _ = cycles("start\n    STI R0, *AR0\n    IDLE\n", bases=ON_CHIP,
                          regions=slow, regs={"AR0": EXT})
    assert result.cycles == 4 + 1
    # code in STRB0 too: the fetch (3) and the read (3) share the bus: 6; IDLE fetched 3
    _, result, _ = cycles("start\n    LDI *AR0, R0\n    IDLE\n", regions=slow,
                          regs={"AR0": EXT})
    assert result.cycles == 6 + 3


LOOP = """
    start
        RPTB end
        ADDI 1, R0
    end ADDI 2, R1
        IDLE
"""


def test_external_code_on_chip_and_cached():
    slow = c32_map(strb0_wait=3)        # an external fetch: 1 + 3 = 4 cycles
    # cache off: RPTB 4 + 3; 5 trips x 2 words x 4; IDLE 4: 7 + 40 + 4 = 51
    _, result, _ = cycles(LOOP, regions=slow, regs={"RC": 4})
    assert result.cycles == 51
    # the same code in RAM0: 4 + 10 + 1 = 15
    _, result, _ = cycles(LOOP, regions=slow, bases=ON_CHIP, regs={"RC": 4})
    assert result.cycles == 15
    # cache on (ST.CE): RPTB misses (7); the first trip's two words miss (4 + 4); the other
    # 4 trips hit (4 x 2 x 1); IDLE misses (4): 7 + 8 + 8 + 4 = 27
    m, result, _ = cycles(LOOP, regions=slow, regs={"RC": 4, "ST": CE})
    assert result.cycles == 27
    assert m.profile()[TEXT + 1] == 4 + 4 * 1
    # cache frozen while empty: nothing is loaded, every fetch goes to the bus: 51
    _, result, _ = cycles(LOOP, regions=slow, regs={"RC": 4, "ST": CE | CF})
    assert result.cycles == 51


def test_cache_segments_are_replaced_least_recently_used():
    slow = c32_map(strb0_wait=1)         # a miss: 2 cycles, a hit 1
    # words in three 32-word segments A (0x400), B (0x420), C (0x440), fetched A0 B0 A1 C0 A2.
    # A0 BR b: segment miss, A into segment 0: 4 + 1 wait state = 5; B0 BR a2: B into
    # segment 1: 5; A1 BR c: A held, word miss: 5; C0 BR a3: C replaces the least recently
    # used segment, B's: 5; A2 IDLE: A held, word miss: 1 + 1 = 2.  22 in all
    # again from A0: A0 hit 4; B0 miss, replaces C (A was used last): 5; A1 hit 4; C0 miss,
    # replaces B: 5; A2 hit 1.  19 in all (first in, first out would have replaced A)
    src = """
    start BR b
    a2  BR c
    a3  IDLE
        .space 29
    b   BR a2
        .space 31
    c   BR a3
    """
    m, result, _ = cycles(src, regions=slow, regs={"ST": CE})
    assert result.cycles == 5 + 5 + 5 + 5 + 2
    m.pc = TEXT
    assert m.run(100).cycles == 4 + 5 + 4 + 5 + 1


# ---- the FIR anchor (c3x.md §8: N taps, N + 6 ... N + 8 cycles) -------------------------------

FIR = """
    start
        MPYF3 *AR0++, *AR1++%, R0
        LDF 0, R2
        RPTS {taps_minus_2}
        MPYF3 *AR0++, *AR1++%, R0
     || ADDF3 R0, R2, R2
        ADDF R0, R2
        STF R2, *AR2
        IDLE
"""


@pytest.mark.parametrize("taps", [8, 32, 64])
def test_fir_anchor(taps):
    regs = {"AR0": BUF0, "AR1": BUF1, "BK": taps, "AR2": RAM1 + 0xF0}
    src = FIR.format(taps_minus_2=taps - 2)
    # code in STRB0 (0 wait states), coefficients in RAM0, samples in RAM1:
    # MPYF3 1, LDF 1, RPTS 4, N - 1 trips of the pair 1 each, ADDF 1, STF 1 = N + 7; IDLE 1
    _, result, _ = cycles(src, regs=regs)
    assert result.cycles - 1 == taps + 7
    assert taps + 6 <= result.cycles - 1 <= taps + 8
    # code and coefficients in RAM0, samples in RAM1: 2 accesses to RAM0 a word, no stall
    _, result, _ = cycles(src, regs=regs, bases=ON_CHIP)
    assert result.cycles - 1 == taps + 7
    # the samples in RAM0 too: the first MPYF3 (fetch + 2 reads in one block) stalls 1, and
    # so does the pair's first trip (fetched); the other N - 2 trips are not fetched and fit:
    # N + 9, a conflict the anchor's N + 6 ... 8 leaves out
    regs["AR1"] = RAM0 + 0x40                        # the circular buffer in RAM0
    _, result, _ = cycles(src, regs=regs, bases=ON_CHIP)
    assert result.cycles - 1 == taps + 9


# ---- planted faults --------------------------------------------------------------------------

def check_interlock(**machine):
    m, result, _ = run("start\n    LDI R1, AR0\n    LDI *AR0, R0\n    IDLE\n",
                       regs={"R1": BUF0}, **machine)
    assert result.cycles == 5


def check_block_limit(**machine):
    _, result, _ = run("start\n    ADDF3 *AR0, *AR1, R0\n    IDLE\n", bases=ON_CHIP,
                       regs={"AR0": BUF0, "AR1": BUF0 + 1}, **machine)
    assert result.cycles == 3


def test_planted_faults_are_caught(monkeypatch):
    python_loop = {"loop": core.run_table.py_func}     # module names looked up at run time
    monkeypatch.setattr(core, "charge", pipeline.charge.py_func)
    check_interlock(**python_loop)
    check_block_limit(**python_loop)
    with monkeypatch.context() as mp:                  # the interlock dropped
        mp.setattr(pipeline, "EXECUTE_LAG", -1)
        with pytest.raises(AssertionError):
            check_interlock(**python_loop)

    counted = pipeline._access

    def no_limit(pcost, a, write, r0, r1, bus, per):  # on-chip accesses left uncounted
        if pcost[a >> 8] & 15 in (L.R_RAM0, L.R_RAM1):
            return r0, r1, bus, per
        return counted(pcost, a, write, r0, r1, bus, per)

    with monkeypatch.context() as mp:
        mp.setattr(pipeline, "_access", no_limit)
        with pytest.raises(AssertionError):
            check_block_limit(**python_loop)
