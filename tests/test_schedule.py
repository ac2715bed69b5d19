"""The modelled schedule (firmware_model.schedule): small streams against hand-scheduled counts.

The oracles are the C3x structures of docs/reference/c3x.md §8 counted by hand from §7.2 (one
cycle per word, 4 per repeat setup), written out in each test, not the module's output.
"""

from collections import Counter

import pytest

from dsp.formats import make_arith
from dsp.trace.tracer import trace_paths
from firmware_model import untraced_streams
from firmware_model.accounting import Ledger, expand
from firmware_model.adc import AdcConfig
from firmware_model.compiled_isr import CompiledIsr
from firmware_model.isr_tapes import window_ends
from firmware_model.memmap import C32_MAP
from firmware_model.modelled import model_schedules, table_counts
from firmware_model.program import HOMES, Firmware
from firmware_model.schedule import (
    EXTERNAL,
    MIN_TRIPS,
    ONCHIP,
    Instr,
    fold,
    loops,
    order,
    pair,
    schedule,
    sets_flags,
    traced_stream,
)
from host.features import default_config


def _dot(n, mem=ONCHIP):
    """acc + sum x_i y_i, x and y loaded from ``mem``, acc in a register."""
    out, acc = [], "acc"
    for i in range(n):
        out += [Instr("LDF", (f"x{i}",), (), (mem,)), Instr("LDF", (f"y{i}",), (), (mem,)),
                Instr("MPYF", (f"p{i}",), (f"x{i}", f"y{i}")),
                Instr("ADDF", (f"a{i}",), (acc, f"p{i}"))]
        acc = f"a{i}"
    return out


@pytest.mark.parametrize("n", [MIN_TRIPS + 1, 16, 50])
def test_dot_product_is_rpts_of_parallel_pairs(n):
    """MPYF3 *AR0++, *AR1++, R0; RPTS n-2 of MPYF3 || ADDF3; ADDF3: 1 + 4 + (n-1) + 1 = n + 5
    (§8's n + 6 with the LDF 0 that clears the sum; here the sum starts in a register)."""
    s = schedule(_dot(n))
    assert s.cycles == n + 5
    assert s.words.count("MPYF||ADDF") == n - 1 and s.loops == [(1, 1, n - 1)]


def test_external_operands_are_not_folded_nor_paired():
    """From external SRAM every load stays a load and no word pairs a memory operand (the bus
    serves one access per cycle): LDF, LDF, MPYF, ADDF per term, a 4-word RPTB body:
    4 n + 4."""
    n = 10
    s = schedule(_dot(n, EXTERNAL))
    assert s.cycles == 4 * n + 4
    assert s.mix["LDF"] == 2 * n and s.mix["RPTB"] == 1


def test_a_dependent_chain_never_pairs():
    """y = a b, z = y + c, w = z d, ...: each reads the one before -- one word each (fewer than
    MIN_TRIPS repetitions of the MPYF, ADDF body: straight-line)."""
    chain, prev = [], "a"
    for i in range(2 * (MIN_TRIPS - 1)):
        op = "MPYF" if i % 2 == 0 else "ADDF"
        chain.append(Instr(op, (f"v{i}",), (prev, f"k{i}")))
        prev = f"v{i}"
    chain.append(Instr("STF", (("w",),), (prev,), (ONCHIP,)))
    s = schedule(chain)
    assert s.words == [i.op for i in chain] and s.cycles == 2 * (MIN_TRIPS - 1) + 1


def test_a_store_pairs_with_independent_arithmetic_only():
    """ADDF3 r = a + b, STF r: dependent, 2 words; ADDF3 r = a + b, STF q (q older): 1 word."""
    dep = [Instr("ADDF", ("r",), ("a", "b")), Instr("STF", ("m",), ("r",), (ONCHIP,))]
    ind = [Instr("ADDF", ("r",), ("a", "b")), Instr("STF", ("m",), ("q",), (ONCHIP,))]
    assert schedule(dep).words == ["ADDF", "STF"]
    assert schedule(ind).words == ["ADDF||STF"]


def test_a_parallel_word_takes_at_most_two_memory_operands():
    """MPYF3 of two on-chip operands || ADDF3 of one more: three memory reads, no pair; with
    the ADDF3 on registers: one word.  STF || STF and LDF || LDF on chip: one word each."""
    mpy = Instr("MPYF", ("p",), (), (ONCHIP, ONCHIP))
    assert schedule([mpy, Instr("ADDF", ("s",), ("a",), (ONCHIP,))]).words == ["MPYF", "ADDF"]
    assert schedule([mpy, Instr("ADDF", ("s",), ("a", "b"))]).words == ["MPYF||ADDF"]
    stores = [Instr("STF", ("m1",), ("a",), (ONCHIP,)), Instr("STF", ("m2",), ("b",), (ONCHIP,))]
    assert schedule(stores).words == ["STF||STF"]
    loads = [Instr("LDF", ("a",), (), (ONCHIP,)), Instr("LDF", ("b",), (), (ONCHIP,)),
             Instr("STF", ("m1",), ("a",), (ONCHIP,)), Instr("STF", ("m2",), ("b",), (ONCHIP,))]
    assert schedule(loads).words == ["LDF||LDF", "STF||STF"]     # a store's source: a register


def test_a_load_read_by_an_instruction_without_room_stays():
    """x read by MPYF3 (room) and by RND (a one-source instruction: room 1) folds into both;
    x read by a store (no memory source) stays a load."""
    both = [Instr("LDF", ("x",), (), (ONCHIP,)), Instr("MPYF", ("p",), ("x", "y")),
            Instr("RND", ("r",), ("x",))]
    assert schedule(both).mix["LDF"] == 0
    kept = [Instr("LDF", ("x",), (), (ONCHIP,)), Instr("MPYF", ("p",), ("x", "y")),
            Instr("STF", ("m",), ("x",), (ONCHIP,))]
    assert schedule(kept).mix["LDF"] == 1


def test_short_runs_stay_straight_line():
    """MIN_TRIPS - 1 repetitions of a word: straight-line, no setup; MIN_TRIPS: RPTS + 4."""
    few = [Instr("NEGF", (f"n{i}",), (f"x{i}",)) for i in range(MIN_TRIPS - 1)]
    assert schedule(few).cycles == MIN_TRIPS - 1 and not schedule(few).loops
    many = [Instr("NEGF", (f"n{i}",), (f"x{i}",)) for i in range(MIN_TRIPS)]
    assert schedule(many).cycles == MIN_TRIPS + 4


def test_a_table_count_is_a_loop_at_any_count():
    """Three trips of a word: straight-line in fixed code (3 cycles); over a table count of 3
    (a recall's rules) an RPTS: 3 + 4 = 7; a count the tables do not have stays straight."""
    three = [Instr("NEGF", (f"n{i}",), (f"x{i}",)) for i in range(3)]
    assert schedule(three).cycles == 3
    assert schedule(three, frozenset({3})).cycles == 7
    assert schedule(three, frozenset({4, 5})).cycles == 3


# ---- the issue order: dependencies and the status register --------------------------------

def _newton(tag, steps):
    """y' = y (2 - v y), ``steps`` times: MPYF, SUBF, MPYF per step, each reading the last."""
    out, y = [], f"{tag}y0"
    for i in range(steps):
        out += [Instr("MPYF", (f"{tag}m{i}",), (f"{tag}v", y)),
                Instr("SUBF", (f"{tag}s{i}",), ("two", f"{tag}m{i}")),
                Instr("MPYF", (f"{tag}y{i + 1}",), (y, f"{tag}s{i}"))]
        y = f"{tag}y{i + 1}"
    return out


def test_independent_chains_interleave():
    """Two Newton chains of 4 steps (12 instructions each): alone each is serial, 12 words.
    In program order the greedy pairing reaches the second chain from the first's tail only
    (18 words); interleaved by the critical path, per step MPYF a; MPYF b || SUBF a;
    SUBF b || MPYF a; MPYF b -- 4 words for 6 instructions, 16 for both chains."""
    a, b = _newton("a", 4), _newton("b", 4)
    assert schedule(a).cycles == schedule(b).cycles == 12
    both = schedule(a + b)
    assert both.cycles == 16 < 2 * 12 and not both.loops
    assert both.words[:4] == ["MPYF", "MPYF||SUBF", "MPYF||SUBF", "MPYF"]
    assert len(pair(fold(a + b))) == 18


def _check_dependencies(stream, issue):
    """Every value is read after its writer (program order's last before the reader) and
    before the next writer, in the issue order ``issue`` (indices into ``stream``)."""
    at = {}
    for q, k in enumerate(issue):
        at.setdefault(k, q)
    writer = {}
    for k, ins in enumerate(stream):
        for v in ins.src:
            if v in writer:
                assert at[writer[v]] < at[k], (k, v)
        for v in ins.dst:
            writer[v] = k
    for k, ins in enumerate(stream):                      # write after read
        for j in range(k):
            if set(stream[j].src) & set(ins.dst):
                assert at[j] < at[k], (j, k)


def test_a_dependent_chain_is_never_read_before_it_is_written():
    """Random streams of arithmetic on a few reused registers (write after read and write after
    write as well as read after write): in both issue orders every read sees its value."""
    import random
    rng = random.Random(7)
    for _ in range(30):
        stream = [Instr(rng.choice(["MPYF", "ADDF", "SUBF", "NEGF"]), (f"r{rng.randrange(6)}",),
                        tuple(f"r{rng.randrange(6)}" for _ in range(rng.randrange(1, 3))))
                  for _ in range(40)]
        for critical in (False, True):
            _check_dependencies(stream, order(stream, critical))


def _check_flags(stream, issue):
    """No flag-setting instruction between a conditional load and the instruction whose flags
    it reads (the last flag setter before it writes its condition)."""
    last = None
    for k in issue:
        ins = stream[k]
        if ins.op in ("LDFcond", "LDIcond"):
            assert last is not None and ins.src[0] in stream[last].dst, \
                f"{ins} reads the flags of {stream[last] if last is not None else None}"
        if sets_flags(ins.op):
            last = k


def _flagged_stream():
    """A compare and its conditional load with independent flag setters of longer paths
    (which the critical path puts first) and a condition read twice, the second time after
    an ADDF that sets the flags."""
    out = [Instr("CMPF", ("c",), ("a", "b")),
           Instr("LDFcond", ("r",), ("c", "p", "q")),
           Instr("ADDF", ("t",), ("r", "k")),
           Instr("LDFcond", ("u",), ("c", "t", "q")),
           Instr("STF", ("mu",), ("u",), (ONCHIP,))]
    return out + _newton("x", 3) + _newton("z", 2)


@pytest.mark.parametrize("critical", [False, True])
def test_no_flag_setter_between_a_compare_and_its_conditional_load(critical):
    """The status register: in the issue order no flag setter falls between a compare and a
    conditional load of its condition; the second LDFcond of c, after the ADDF that set the
    flags, has the CMPF again before it (2 CMPF words in the schedule)."""
    stream = _flagged_stream()
    issue = order(stream, critical)
    _check_flags(stream, issue)
    _check_dependencies(stream, [k for k in issue])
    assert [stream[k].op for k in issue].count("CMPF") == 2
    assert schedule(stream).mix["CMPF"] == 2


def test_a_store_beside_a_compare_keeps_the_flags_but_arithmetic_does_not():
    """Pairing moves no flag setter between a compare and its conditional load: CMPF, STF m,
    LDFcond, then an independent MPYF and two stores: the MPYF may not join STF m (MPYF3 || STF
    there would set the flags before the LDFcond); it takes the next store's slot: CMPF, STF,
    LDFcond, MPYF || STF, STF.  The STF beside an MPYF before any compare: one word."""
    held = [Instr("CMPF", ("c",), ("a", "b")), Instr("STF", ("m",), ("s",), (ONCHIP,)),
            Instr("LDFcond", ("r",), ("c", "p", "q")), Instr("MPYF", ("y",), ("e", "f")),
            Instr("STF", ("n",), ("r",), (ONCHIP,)), Instr("STF", ("o",), ("y",), (ONCHIP,))]
    words = pair(held)
    assert words == ["CMPF", "STF", "LDFcond", "MPYF||STF", "STF"], words
    free = [Instr("MPYF", ("y",), ("e", "f")), Instr("STF", ("m",), ("s",), (ONCHIP,))]
    assert pair(free) == ["MPYF||STF"]


def test_stores_keep_their_order():
    """Stores issue in program order (the values name words, not addresses: two stores may be
    to the same word): ADDF r; STF r; STF q -- the second store, ready first, neither issues
    nor pairs ahead of the first (ADDF3 || STF q would): ADDF, STF || STF."""
    stream = [Instr("ADDF", ("r",), ("a", "b")), Instr("STF", ("w1",), ("r",), (ONCHIP,)),
              Instr("STF", ("w2",), ("q",), (ONCHIP,))]
    for critical in (False, True):
        assert order(stream, critical) == [0, 1, 2]
    assert schedule(stream).words == ["ADDF", "STF||STF"]


def test_a_store_waits_for_the_reads_before_it():
    """A store may overwrite a word read before it (a restart's zero into a lane's S): an LDF
    of the word and a store of an independent value after it issue in that order."""
    stream = [Instr("LDF", ("s",), (), (ONCHIP,)), Instr("MPYF", ("v",), ("s", "k")),
              Instr("STF", ("s word",), ("zero",), (ONCHIP,))]
    assert order(stream, True) == [0, 1, 2]


def test_the_stack_keeps_its_order():
    """PUSHF a, POP a' and PUSHF b, POP b' of two independent routines (the exponent seeds):
    one stack, so the four keep program order however the rest interleaves."""
    stream = [Instr("PUSHF", ("ta",), ("a",)), Instr("POP", ("ia",), ("ta",)),
              Instr("PUSHF", ("tb",), ("b",)), Instr("POP", ("ib",), ("tb",))]
    stream += _newton("b", 3)
    issue = order(stream, True)
    assert [k for k in issue if k < 4] == [0, 1, 2, 3]


def test_the_recall_still_forms_its_loops():
    """The SONFIN recall's schedule (a small network on chip, the tables' counts) keeps the
    repeat loops of its program order: every loop the program-order schedule finds is in the
    modelled schedule, which costs no more."""
    import numpy as np

    from dsp.sonfin_tables import SonfinNetwork
    from firmware_model.loader import load_tables
    from firmware_model.tables import FeatureSelection, InputScaling
    from host.exporter import export_tables
    from host.features import feature_names
    n, r = 3, 4
    rng = np.random.default_rng(0)
    net = SonfinNetwork(mf_input=np.repeat(np.arange(n), r), mf_centre=rng.normal(size=n * r),
                        mf_width=1.0 + rng.random(n * r),
                        rule_mf=np.array([[j * r + i for j in range(n)] for i in range(r)]),
                        consequent=np.pad(rng.normal(size=(2, r, 1)), ((0, 0), (0, 0), (0, n))),
                        term_mask=np.zeros((2, r, n), dtype=bool),
                        labels=("normal", "imbalance"), lt=None)
    cfg = default_config("ct", window=64)
    idx = tuple(range(0, 2 * n, 2))
    sel = FeatureSelection(idx, tuple(feature_names("ct")[i] for i in idx))
    tables = load_tables(export_tables(net, config=cfg, selection=sel, number_format="c3x",
                                       scaling=InputScaling(np.zeros(n), np.ones(n))))
    fw = Firmware(tables.config, fmt="c3x", batch=1, settle=0, tables=tables)
    path = window_ends(fw)[0]
    stream, _ = traced_stream(path, path.section_ops()["sonfin"], ONCHIP, expand)
    counts = table_counts(fw)
    folded = fold(stream)
    words = pair([folded[k] for k in order(folded, critical=False)])
    first = loops(words, counts)
    s = schedule(stream, counts)
    assert first and s.loops
    assert {(b, t) for _, b, t in first} == {(b, t) for _, b, t in s.loops}
    assert s.cycles <= len(words) + sum(4 for _ in first)


# ---- the fixed sequences (firmware_model.untraced_streams) ------------------------------------

def test_acquire_schedules_as_ten_words_by_hand():
    """19 instructions; LDI count and LDI latch fold into ADDI3 / SUBI3, the three scale
    constants into the MPYF3s: 14.  By hand: LDI flag || STI 0 (flag clear); ADDI3 count +
    period (two memory operands: no partner); SUBI3 - latch || STI count; then each of delta,
    y1, y2: FLOAT, MPYF3, its STF in the next FLOAT's slot -- FLOAT, MPYF, FLOAT||STF, MPYF,
    FLOAT||STF, MPYF, STF: 3 + 7 = 10 (the last STF has no later partner)."""
    s = schedule(untraced_streams.acquire(ONCHIP))
    assert s.cycles == 10 and s.mix["LDI||STI"] == 1 and s.mix["SUBI||STI"] == 1
    # from external memory nothing folds or pairs: one word each
    assert schedule(untraced_streams.acquire(EXTERNAL)).cycles == 19


def test_decision_schedules_as_twelve_words_by_hand():
    """Without rails and flat lanes: 17 instructions; LDI flag folds into AND3, LDI class into
    CMPI and the class word's LDIcond, LDI run into ADDI3 and the held run's LDIcond (LDI
    alarm stays: its LDIcond already reads the 1 from memory): 14.  One status register: in
    program order the held run's LDIcond reads the undecided test after CMPI class (a second
    CMPI); issued as CMPI class, LDIcond run, then CMPI undecided with both its LDIconds, it
    takes one.  The only partners are the stores: STI 0 to the flag beside an integer op, STI
    run || STI alarm at the end (the alarm's store waits for its LDIcond, the last
    instruction): 14 - 2 = 12."""
    s = schedule(untraced_streams.decision(ONCHIP, rails=False, flat=False))
    assert s.cycles == 12 and s.words[-1] == "STI||STI"


@pytest.mark.parametrize("hardware", [False, True])
@pytest.mark.parametrize("signal", [False, True])
def test_untraced_streams_hold_the_charged_mixes(hardware, signal):
    """Each stream is the firmware's own mix, instruction for instruction: acquire as
    Firmware._acquire_words counts it (hardware and ideal front end), the decision as
    Firmware.decision_counts (rails with the hardware front end, flat with the signal
    lanes)."""
    cfg = default_config("ct", window=32, orders=signal, signal=signal)
    fw = Firmware(cfg, fmt="c3x", batch=2, settle=0, adc=AdcConfig() if hardware else None,
                  tick_s=1e-6 if hardware else None)
    assert untraced_streams.mix(untraced_streams.acquire(ONCHIP)) == fw.acquire_counts()
    assert untraced_streams.mix(untraced_streams.decision(ONCHIP, rails=hardware, flat=signal)) == \
        fw.decision_counts()


def test_an_uncharged_op_loads_nothing():
    """A restart (``ar.restart``: a select charged nothing, the window's first sample) passes
    its word through: the stream of restart + ADDF + STF is ADDF, STF -- no load of the
    restart's cleared constant."""
    def step(ar, s, x):
        w = ar.restart(x["first"], s["m"], ar.encode(0.0))
        return {"m": ar.store(ar.add(w, x["y"]))}, {}

    path = trace_paths(step, make_arith("c3x"), {"m": ("word", 0.0)},
                       {"first": "bool", "y": "reg"})[0][0]
    stream, charged = traced_stream(path, [(0, len(path.ops))], ONCHIP)
    assert [i.op for i in stream] == ["ADDF", "STF"] and charged == Counter(ADDF=1, STF=1)



def test_constants_and_own_words_take_their_own_memory():
    """m' = m c + y c, m a stored word (LOAD ... STORE), c a table word (a load of a concrete
    word): with ``const_mem`` EXTERNAL and ``mem`` ONCHIP the table word is one external LDF
    (read once, kept in a register) and the LOAD / STORE are on chip.  By hand (§7.2, §7.3):
    LDF c (external: folds into nothing); MPYF3 *m, c (the on-chip m folded); MPYF3 y, c;
    ADDF3; STF -- 5 words, between all on chip (c and m folded: 2 MPYF3, ADDF3, STF = 4) and
    all external (LDF m and LDF c alone: 6).  ``const_mem`` defaults to ``mem``.  A literal
    constant (``ar.const``) in c's place is not a table word: it goes to ``lit_mem``."""
    def step(ar, s, x, literal=False):
        c = ar.const(1.5) if literal else ar.load(ar.encode(1.5))
        return {"m": ar.store(ar.add(ar.mul(ar.load(s["m"]), c), ar.mul(x["y"], c)))}, {}

    path = trace_paths(step, make_arith("c3x"), {"m": ("word", 0.0)}, {"y": "reg"})[0][0]
    span = [(0, len(path.ops))]
    split, charged = traced_stream(path, span, ONCHIP, const_mem=EXTERNAL)
    assert charged == Counter(LDF=1, MPYF=2, ADDF=1, STF=1)
    tags = Counter((i.op, "const" if i.op == "LDF" and not i.src else "own", i.mem)
                   for i in split if i.mem)
    assert tags == Counter({("LDF", "const", (EXTERNAL,)): 1, ("LDF", "own", (ONCHIP,)): 1,
                            ("STF", "own", (ONCHIP,)): 1})
    assert schedule(split).cycles == 5
    for mem, cycles in ((ONCHIP, 4), (EXTERNAL, 6)):
        alone = traced_stream(path, span, mem)[0]
        assert alone == traced_stream(path, span, mem, const_mem=mem)[0]
        assert schedule(alone).cycles == cycles
    lit = trace_paths(lambda ar, s, x: step(ar, s, x, literal=True), make_arith("c3x"),
                      {"m": ("word", 0.0)}, {"y": "reg"})[0][0]
    span = [(0, len(lit.ops))]
    assert schedule(traced_stream(lit, span, ONCHIP, const_mem=EXTERNAL)[0]).cycles == 4
    assert schedule(traced_stream(lit, span, ONCHIP, const_mem=EXTERNAL,
                                  lit_mem=EXTERNAL)[0]).cycles == 5


@pytest.mark.parametrize("signal", [False, True])
def test_the_window_count_and_its_reciprocal_are_scheduled(signal):
    """The window kernel's whole mix per sample -- its lanes (the ISR tape's section) and the
    count, first-sample test and 1/n outside the tape (CompiledIsr.once) -- is in its modelled
    schedule: nothing of it is priced alone; so are acquire's."""
    cfg = default_config("ct", window=32, orders=signal, signal=signal)
    fw = Firmware(cfg, fmt="c3x", batch=1, settle=0, adc=AdcConfig(), tick_s=1e-6)
    ram = {r.name: r for r in C32_MAP}
    ledger = Ledger({k: ram["RAM0"] for k in HOMES}, ram["RAM1"])
    fw.attach(ledger)
    model_schedules(fw)
    isr = CompiledIsr(fw, engine="interp")
    window = expand(Counter(isr.tape.section_counts[0]["window"]) + isr.once)
    assert {"RECIP", "FLOAT", "CMPI"} & set(isr.once) and not window - ledger.schedules[
        "window"][0]
    assert ledger.schedules["acquire"][0] == fw.acquire_counts()
