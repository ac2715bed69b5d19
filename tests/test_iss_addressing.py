"""Every addressing mode of the simulator against the address sequences of SPRU031 ch. 6,
worked out here by hand (indirect, circular) or by a one-line formula (bit-reversed).

Memory holds ``address & 0xFFFF`` at each word, so a loaded value names the address read.
"""

import pytest

from iss_helpers import M32, RAM0, RAM1, TEXT, run

BASE = RAM0 + 0x40


def machine(body, **regs):
    """``body`` (run()'s layout) loaded, memory filled, registers set."""
    m, _, prog = run(body, budget=0)
    for a in range(RAM0, RAM1 + 0x100):
        m.write(a, a & 0xFFFF)
    for name, value in regs.items():
        m[name] = value & M32
    return m, prog


INDIRECT = [   # operand, EA - AR0, AR0 after - AR0   (disp 3, IR0 = 2, IR1 = -5)
    ("*AR0", 0, 0), ("*+AR0(3)", 3, 0), ("*-AR0(3)", -3, 0), ("*++AR0(3)", 3, 3),
    ("*--AR0(3)", -3, -3), ("*AR0++(3)", 0, 3), ("*AR0--(3)", 0, -3), ("*+AR0", 1, 0),
    ("*AR0++", 0, 1), ("*+AR0(IR0)", 2, 0), ("*-AR0(IR1)", 5, 0), ("*++AR0(IR1)", -5, -5),
    ("*--AR0(IR0)", -2, -2), ("*AR0++(IR1)", 0, -5), ("*AR0--(IR0)", 0, -2),
    ("*++AR0(IR0)", 2, 2), ("*+AR0(255)", 255, 0),
]


@pytest.mark.parametrize("operand, ea, after", INDIRECT)
def test_indirect_modes(operand, ea, after):
    m, _ = machine(f"start\n    LDI {operand}, R0\n    IDLE\n", AR0=BASE, IR0=2, IR1=-5)
    assert m.run(10).status == "idle"
    assert m["R0"] == (BASE + ea) & 0xFFFF
    assert m["AR0"] == BASE + after


def test_direct_uses_dp_page():
    m, _ = machine("start\n    LDP @0x87FE33\n    LDI @0x87FE33, R0\n"
                   "    STI R0, @0x87FE34\n    IDLE\n")
    m.run(10)
    assert m["DP"] == 0x87 and m["R0"] == 0xFE33 and m.read(0x87FE34) == 0xFE33


def test_three_operand_memory_sources_and_the_kept_update():
    m, _ = machine("start\n    ADDI3 *AR0++(IR0), *AR1--, R0\n    IDLE\n", AR0=BASE, AR1=BASE + 8,
                   IR0=3)
    m.run(10)
    assert m["R0"] == (BASE & 0xFFFF) + ((BASE + 8) & 0xFFFF)
    assert (m["AR0"], m["AR1"]) == (BASE + 3, BASE + 7)
    # both operands on AR0 (src2 first as written): both read the old AR0, and src1's
    # update is the one kept [TI §13.4.2]
    m, _ = machine("start\n    ADDI3 *AR0++, *AR0++(IR0), R0\n    IDLE\n", AR0=BASE, IR0=5)
    m.run(10)
    assert m["R0"] == 2 * (BASE & 0xFFFF) and m["AR0"] == BASE + 5


def _sequence(operand, start, count, **regs):
    """The addresses ``LDI operand`` reads, ``count`` times in a RPTB loop."""
    out = RAM1
    m, _ = machine(f"""
    start
        RPTB end
        LDI {operand}, R1
    end STI R1, *AR1++
        IDLE
    """, AR0=start, AR1=out, RC=count - 1, **regs)
    assert m.run(10 * count).status == "idle"
    return [m.read(out + k) for k in range(count)], m["AR0"]


CIRCULAR = [   # operand, BK, buffer start, first index, indices read (by hand), IR0
    ("*AR0++%", 6, RAM0 + 0x08, 4, [4, 5, 0, 1, 2, 3, 4, 5, 0, 1], 0),
    ("*AR0++(IR0)%", 6, RAM0 + 0x08, 4, [4, 0, 2, 4, 0, 2, 4, 0, 2, 4], 2),
    ("*AR0--%", 6, RAM0 + 0x08, 1, [1, 0, 5, 4, 3, 2, 1, 0, 5, 4], 0),
    ("*AR0++(5)%", 6, RAM0 + 0x08, 0, [0, 5, 4, 3, 2, 1, 0, 5, 4, 3], 0),
    ("*AR0--(IR0)%", 5, RAM0 + 0x18, 1, [1, 3, 0, 2, 4, 1, 3, 0, 2, 4], 3),
    # BK = 8 needs a 16-word boundary (2**K > BK): the block is RAM0+0x10 .. +0x17
    ("*AR0++%", 8, RAM0 + 0x10, 6, [6, 7, 0, 1, 2, 3, 4, 5, 6, 7], 0),
]


@pytest.mark.parametrize("operand, bk, start, first, indices, ir0", CIRCULAR)
def test_circular_buffer_sequences(operand, bk, start, first, indices, ir0):
    seen, _ = _sequence(operand, start + first, len(indices), BK=bk, IR0=ir0)
    assert seen == [(start + i) & 0xFFFF for i in indices]


@pytest.mark.parametrize("bits", [3, 4, 6])
def test_bit_reversed_sequence(bits):
    size = 1 << bits
    start = RAM0 + 0x80                                  # a multiple of the size
    seen, ar0 = _sequence("*AR0++(IR0)B", start, size, IR0=size // 2)
    order = [int(format(i, f"0{bits}b")[::-1], 2) for i in range(size)]
    assert seen == [(start + i) & 0xFFFF for i in order]
    assert ar0 == start                                  # one pass wraps to the start


def test_nop_with_an_operand_updates_its_register():
    m, _ = machine("start\n    NOP *AR3++(IR1)\n    IDLE\n", AR3=BASE, IR1=7)
    m.run(10)
    assert m["AR3"] == BASE + 7


def test_program_starts_where_asked():
    m, _ = machine("start\n    IDLE\n")
    assert m.pc == TEXT
