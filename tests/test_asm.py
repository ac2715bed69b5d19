"""The assembler as a firmware engineer uses it: source files in, image, map and listing out.

Expected words are packed here from SPRU031's field layouts (the helpers below), not by the
assembler's encoder; ``.float`` words are checked against ``dsp.formats.c3x.encode`` and a few
hand-read words.  Every diagnostic must name ``file:line``.
"""

import textwrap

import pytest

from dsp.formats import c3x
from firmware_model.asm import AsmError, assemble, assemble_file

# SPRU031 ch. 13 opcodes and codes used below
LDI, LDF, ADDI, ADDF, STI, NOP = 0x10, 0x0E, 0x04, 0x03, 0x2A, 0x19
G_REG, G_DIRECT, G_INDIRECT, G_IMM = 0, 1, 2, 3
R0, R1, R2, AR0, DP = 0, 1, 2, 8, 16
U, NZ = 0x00, 0x06


def general(op, g, dst, src):
    """``000 op6 G2 dst5 src16``."""
    return op << 23 | g << 21 | dst << 16 | src & 0xFFFF


def ldp(page):
    """LDP: the conditional LDI ``0101 cond=U G=imm dst=DP page``."""
    return 0b0101 << 28 | U << 23 | G_IMM << 21 | DP << 16 | page


def bcond(cond, disp, *, delayed=0):
    """``011010 B=1 000 D cond5 disp16``: PC-relative."""
    return 0b011010 << 26 | 1 << 25 | delayed << 21 | cond << 16 | disp & 0xFFFF


def br(address):
    """``0110000 D=0 a24``."""
    return 0b0110000 << 25 | address


def par_mpy_add(src1, src2, src3, src4, *, d1=0, d2=0, op=0, p=0):
    """``10 op4 P2 D1 D2 src1(3) src2(3) src3(8) src4(8)``."""
    return (0b10 << 30 | op << 26 | p << 24 | d1 << 23 | d2 << 22 | src1 << 19 | src2 << 16
            | src3 << 8 | src4)


def ind8(mod, ar):
    """The parallel formats' indirect field ``mod5 ar3``."""
    return mod << 3 | ar


def asm(text, bases=None, tmp_path=None):
    """Assemble source; with ``tmp_path``, from a file named prog.asm.

    A block starting with a newline is dedented: its least indented line (a label or a comment)
    sits in column 1.
    """
    if text.startswith("\n"):
        text = textwrap.dedent(text)[1:]
    if tmp_path is None:
        return assemble(text, bases, path="prog.asm")
    f = tmp_path / "prog.asm"
    f.write_text(text)
    return assemble_file(f, bases)


def refused(text, line, match, bases=None):
    """The AsmError of ``text``, checked to name prog.asm:line and to match ``match``."""
    with pytest.raises(AsmError, match=match) as info:
        asm(text, bases)
    assert str(info.value).startswith(f"prog.asm:{line}: "), str(info.value)
    assert info.value.line == line
    return info.value


PROGRAM = """
            .global start, table
            .text
    start:  LDP   @table
            LDI   @count, R0        ; direct: low 16 bits of count's address
            BR    done              ; forward reference, absolute
    loop:   ADDI  1, R0
            BNZ   loop              ; PC-relative, backward
    done    BU    done
            .data
    table:  .word 1, -1, start, done - start
    count   .word 0x10
"""
BASES = {".text": 0x400, ".data": 0x809800}


def test_two_passes_forward_references_and_section_bases(tmp_path):
    prog = asm(PROGRAM, BASES, tmp_path)
    table, count, loop, done = 0x809800, 0x809804, 0x403, 0x405
    assert prog.sections[".text"] == {
        0x400: ldp(0x80),
        0x401: general(LDI, G_DIRECT, R0, count),
        0x402: br(done),
        0x403: general(ADDI, G_IMM, R0, 1),
        0x404: bcond(NZ, loop - (0x404 + 1)),
        0x405: bcond(U, -1),
    }
    assert prog.sections[".data"] == {
        table: 1, table + 1: 0xFFFFFFFF, table + 2: 0x400, table + 3: 5, count: 0x10}
    assert prog.symbols == {"start": 0x400, "loop": loop, "done": done, "table": table,
                            "count": count}
    assert prog.globals == {"start", "table"}
    assert prog.image() == {**prog.sections[".text"], **prog.sections[".data"]}


def test_symbol_map_and_listing():
    prog = asm(PROGRAM, BASES)
    assert prog.map_text().splitlines()[:2] == ["  000400  g  start", "  000403     loop"]
    rows = prog.listing_text().splitlines()
    assert rows[2] == "    3  000400  50700080  start:  LDP   @table"
    assert rows[0].split() == ["1", ".global", "start,", "table"]
    # one source line with four words lists four rows; the continuation rows have no text
    data = [r for r in prog.listing if r.line == 10]
    assert [(r.address, r.word) for r in data] == [
        (0x809800, 1), (0x809801, 0xFFFFFFFF), (0x809802, 0x400), (0x809803, 5)]
    assert [r.text for r in data][1:] == ["", "", ""]


def test_directives_set_space_align_usect_sect():
    prog = asm("""
        N       .set  4
                .sect "vectors"
                .word isr
                .text
                .space 3
                .align 4
        isr:    NOP
        buf     .usect "ram1", N * 2
        buf2    .usect "ram1", 1
                LDI   @buf2, AR0
                STI   R1, *+AR0(N)
    """, {".text": 0x41, "vectors": 0, "ram1": 0x809C00})
    assert prog.sections["vectors"] == {0: 0x44}
    assert prog.sections[".text"] == {
        0x41: 0, 0x42: 0, 0x43: 0,                    # .space 3, .align 4 added none
        0x44: general(NOP, G_REG, 0, 0),
        0x45: general(LDI, G_DIRECT, AR0, 0x9C08),
        0x46: general(STI, G_INDIRECT, R1, 0b00000 << 11 | 0 << 8 | 4),
    }
    assert "ram1" not in prog.sections                # .usect reserves, holds no words
    assert (prog.symbols["N"], prog.symbols["buf"], prog.symbols["buf2"]) == (
        4, 0x809C00, 0x809C08)


def test_align_pads_with_zero_words():
    prog = asm("""
                NOP
                .align 4
        here:   NOP
    """)
    assert prog.symbols["here"] == 4
    assert [prog.sections[".text"][a] for a in (1, 2, 3)] == [0, 0, 0]


@pytest.mark.parametrize("value, word", [
    (1.0, 0x00000000), (0.5, 0xFF000000), (3.0, 0x01400000),       # (1 + f) 2**e
    (-2.0, 0x00800000), (-1.0, 0xFF800000),                         # (-2 + f) 2**e
    (0.0, 0x80000000),                                              # e = -128
])
def test_float_words_by_hand(value, word):
    """A ``.float`` word read by hand: e8 s1 f23."""
    assert asm(f" .float {value}").sections[".text"] == {0: word}


def test_float_words_equal_the_c3x_encoding():
    values = [0.1, -0.1, 3.14159265, 1e-30, 6.02e23, -123.456, 2.0 ** -20]
    prog = asm(" .float " + ", ".join(repr(v) for v in values))
    assert list(prog.sections[".text"].values()) == [int(c3x.encode(v)) for v in values]


@pytest.mark.parametrize("source, field", [
    ("LDF 3.5, R0", 1 << 12 | 0 << 11 | 1536),        # 1.75 * 2**1
    ("LDF -3.5, R0", 1 << 12 | 1 << 11 | 512),        # (-2 + 0.25) * 2**1
    ("LDF 0, R0", 0x8000),                            # e = -8: zero
    ("LDF 1.0, R0", 0),
    ("LDF -0.75, R0", 0xF << 12 | 1 << 11 | 1024),    # (-2 + 0.5) * 2**-1
])
def test_short_float_immediates(source, field):
    assert asm(" " + source).sections[".text"][0] == general(LDF, G_IMM, R0, field)


def test_a_float_that_is_no_short_float_is_refused():
    refused("        NOP\n        LDF 0.1, R0\n", 2, "not exactly a short float")


def test_parallel_second_half_on_the_next_line():
    prog = asm("""
                MPYF3 *AR0++, *AR1++, R0
        ||      ADDF3 R0, R2, R2
                NOP
    """)
    post_inc = 0b00100                                # *ARn++ : post-increment by 1
    assert prog.sections[".text"] == {
        0: par_mpy_add(R2, R0, ind8(post_inc, 1), ind8(post_inc, 0)),
        1: general(NOP, G_REG, 0, 0),
    }
    assert [(r.line, r.address) for r in prog.listing] == [(1, 0), (2, None), (3, 1)]


# ------------------------------------------------------------------------------ diagnostics


def test_illegal_parallel_pair_names_its_line():
    err = refused("""
                NOP
                ADDI3 R0, *AR0, R1
        ||      STF   R2, *AR1
    """, 2, "illegal parallel pair ADDI3 \\|\\| STF")
    assert "ADDI3" in err.message


def test_three_operand_form_needs_the_3():
    refused("""
        ; ADDF3 without its 3
                ADDF  R0, R1, R2
    """, 2, "the 3-operand form is ADDF3")


@pytest.mark.parametrize("slot", [
    "CALL  there", "BU    there", "BRD   there", "RPTS  3", "RPTB  there", "DBNZ  AR0, there",
    "RETSU", "TRAPU 1",
])
@pytest.mark.parametrize("position", [1, 2, 3])
def test_flow_control_in_a_delay_slot_names_its_line(slot, position):
    nops = "        NOP\n" * (position - 1)
    source = f"        NOP\n        BD    there\n{nops}        {slot}\nthere:  NOP\n"
    err = refused(source, 2 + position, "delay slot of the delayed branch on line 2")
    assert err.line == 2 + position


def test_flow_control_after_the_three_slots_is_allowed():
    prog = asm("""
                BD    there
                NOP
                NOP
                NOP
                CALL  there
        there:  NOP
    """)
    assert prog.sections[".text"][0] == bcond(U, 5 - (0 + 3), delayed=1)


def test_pc_relative_displacement_out_of_range():
    refused("""
                NOP
                BU    far
                .sect "high"
        far:    NOP
    """, 2, "displacement 65534 out of range", {".text": 0, "high": 0x10000})


def test_pc_relative_displacement_at_the_limit():
    prog = asm("""
                BU    far
                .sect "high"
        far:    NOP
    """, {".text": 0, "high": 0x8000})
    assert prog.sections[".text"][0] == bcond(U, 0x7FFF)


def test_undefined_symbol_names_its_line():
    refused("""
        ; a direct operand naming no symbol
                NOP
                LDI   @nowhere, R0
    """, 3, "undefined symbol 'nowhere'")


def test_undefined_global_names_its_line():
    refused("""
        ; declared, never defined
                .global missing
                NOP
    """, 2, "undefined symbol 'missing'")


def test_duplicate_label_names_the_second():
    refused("""
        here:   NOP
                NOP
        here:   NOP
    """, 3, "duplicate symbol 'here'")


@pytest.mark.parametrize("source, match", [
    ("ADDI  R0", "ADDI takes 2 operand\\(s\\), got 1"),
    ("NOP   R0, R1", "NOP takes 0 or 1 operand\\(s\\), got 2"),
    ("BU    a, b", "BU takes 1 operand\\(s\\), got 2"),
    ("MPYF3 R0, R1", "MPYF3 takes 3 operand\\(s\\), got 2"),
])
def test_wrong_operand_count_names_its_line(source, match):
    refused(f"        NOP\n        {source}\n", 2, match)


def test_diagnostics_name_the_file(tmp_path):
    f = tmp_path / "isr.asm"
    f.write_text("        NOP\n        LDI @x, R0\n")
    with pytest.raises(AsmError, match=f"^{f}:2: undefined symbol 'x'$"):
        assemble_file(f)
