"""The modelled schedule (firmware_model.schedule): small streams against hand-scheduled counts.

The oracles are the C3x structures of docs/reference/c3x.md §8 counted by hand from §7.2 (one
cycle per word, 4 per repeat setup), written out in each test, not the module's output.
"""

import pytest

from firmware_model.schedule import EXTERNAL, MIN_TRIPS, ONCHIP, Instr, schedule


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
