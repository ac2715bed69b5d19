"""The assembler and disassembler against GNU binutils' tic4x encoding vectors (docs/assembler.md).

``tests/data/asm_binutils_c3x.csv`` pairs each statement of binutils' ``addressing.s`` and
``opcodes.s`` with the word ``as -m30`` made of it.  The source is binutils' syntax, which is more
lenient than TI's: :func:`normalise` rewrites what binutils alone accepts into TI syntax by the
named rules of ``RULES``, and ``SKIPPED`` lists the rows TI syntax cannot express, with the reason.
Every other row must assemble to its word, and every word must disassemble to text that
assembles back to it.
"""

import csv
import dataclasses
import re
from pathlib import Path

import pytest

from firmware_model.asm import AsmError, assemble_statement, disassemble
from firmware_model.asm import encoding as enc

CSV = Path(__file__).parent / "data" / "asm_binutils_c3x.csv"

# rows TI syntax cannot express, by (source_file, source): why
SKIPPED = {
    ("addressing.s", "ldi start,R0"):
        "binutils reads a bare symbol as direct addressing; in TI syntax a bare symbol is an "
        "immediate and direct is written @start (the row beside it, ldi @start,R0, is compared)",
    ("addressing.s", "callc 1"):
        "binutils reads a bare constant as a raw PC-relative displacement; in TI syntax a "
        "branch operand is the target address, and the assembler computes the displacement",
    ("addressing.s", "ldf 0e-3.5e-1,R0"):
        "binutils' 0e float prefix, and -0.35 is no short float: binutils rounds it to the "
        "nearest one (-0.3499755859375); the assembler refuses an inexact short float",
}
N_ROWS, N_COMPARED = 977, 974

_COND_LOAD = re.compile(r"^LD[FI](?:%s)$" % "|".join(enc.CONDITIONS))
# general-format instructions with a source and a register destination
_TWO_OPERAND = {name for name, spec in enc.GENERAL.items()
                if spec.src and spec.dst and name not in enc.STORES}


def _float_register(mnemonic, ops, paired):
    return mnemonic, [re.sub(r"^F([0-7])$", r"R\1", op, flags=re.I) for op in ops]


def _l_condition(mnemonic, ops, paired):
    return ("LDILT" if mnemonic == "LDIL" else mnemonic), ops


def _lone_register(mnemonic, ops, paired):
    if len(ops) == 1 and (mnemonic in _TWO_OPERAND or _COND_LOAD.match(mnemonic)):
        return mnemonic, ops * 2
    return mnemonic, ops


def _missing_three(mnemonic, ops, paired):
    three = enc.THREE_OP.get(mnemonic + "3")
    if three and (len(ops) == 3 or len(ops) == 2 and (
            paired and three[2] or not three[2] and ops[1].startswith("*"))):
        return mnemonic + "3", ops
    return mnemonic, ops


def _two_operand_three(mnemonic, ops, paired):
    three = enc.THREE_OP.get(mnemonic)
    if three and three[2] and len(ops) == 2:
        return mnemonic, [*ops, ops[1]]
    return mnemonic, ops


# (name, why, rewrite of one instruction: (mnemonic, operands, in a || pair) -> same)
RULES = (
    ("float register", "binutils takes the C4x names F0-F7 for R0-R7 (PUSHF F0)",
     _float_register),
    ("L condition", "binutils takes L for LT (ldil); TI's condition names are LT and N",
     _l_condition),
    ("lone register", "binutils reads ABSF R0 as ABSF R0,R0; TI writes source and destination",
     _lone_register),
    ("missing 3", "binutils takes ADDF for ADDF3 when there are three operands, or two in a "
     "|| pair, and CMPF for CMPF3 when the second operand is indirect; SPRU031 spells the "
     "3-operand forms with the 3, and no reference at hand says asm30 lets it go",
     _missing_three),
    ("two-operand 3-op", "binutils reads ADDF3 R1,R0 as ADDF3 R1,R0,R0 (the words say so); TI "
     "writes the destination", _two_operand_three),
)


def _split(insn):
    head, _, rest = insn.strip().partition(" ")
    return head.upper(), [op.strip() for op in rest.split(",")] if rest.strip() else []


def normalise(source):
    """binutils' statement -> TI syntax, by ``RULES`` in order, and binutils' numbered halves.

    A pair is split at ``||`` or binutils' ``&||`` and joined again with ``||``.
    ``ldf2 a || ldf1 b`` (``ldf1/ldf2``, ``ldi``, ``stf``, ``sti``) names the half written
    first in TI syntax with the 2: it is reordered that way and the numbers dropped.
    """
    halves = [_split(h) for h in re.split(r"&?\|\|", source)]
    paired = len(halves) == 2
    if paired and all(re.match(r"^(LD|ST)[FI][12]$", m) for m, _ in halves):
        halves.sort(key=lambda h: h[0][-1], reverse=True)
        halves = [(m[:-1], ops) for m, ops in halves]
    out = []
    for mnemonic, ops in halves:
        for _name, _why, rule in RULES:
            mnemonic, ops = rule(mnemonic, ops, paired)
        out.append(f"{mnemonic} {', '.join(ops)}".strip())
    return " || ".join(out)


def load_rows():
    """The CSV rows, each with its address, word and the file's label addresses."""
    with open(CSV, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    labels = {}
    for r in rows:
        labels.setdefault(r["source_file"], {}).setdefault(r["label"], int(r["address"], 16))
    for r in rows:
        r["pc"], r["w"] = int(r["address"], 16), int(r["word"], 16)
        r["labels"] = {**labels[r["source_file"]], "start": 0}
    return rows


ROWS = load_rows()


def replay():
    """(compared, mismatches): every row not skipped, assembled against its word."""
    compared, bad = 0, []
    for r in ROWS:
        if (r["source_file"], r["source"]) in SKIPPED:
            continue
        compared += 1
        text = normalise(r["source"])
        try:
            got = assemble_statement(text, r["pc"], r["labels"])
        except AsmError as e:
            bad.append((r["source"], text, str(e)))
            continue
        if got != r["w"]:
            bad.append((r["source"], text, f"{got:08X} != {r['w']:08X}"))
    return compared, bad


def test_every_row_not_skipped_assembles_to_its_word():
    compared, bad = replay()
    assert bad == []
    assert (len(ROWS), compared) == (N_ROWS, N_COMPARED)
    assert compared + len(SKIPPED) == len(ROWS)


def test_skipped_rows_exist_and_fail_as_written():
    """Each skip names a real row, which the assembler refuses or reads otherwise."""
    by_key = {(r["source_file"], r["source"]): r for r in ROWS}
    for key in SKIPPED:
        r = by_key[key]
        try:
            got = assemble_statement(normalise(r["source"]), r["pc"], r["labels"])
        except AsmError:
            continue
        assert got != r["w"], key


def test_every_word_round_trips_through_the_disassembler():
    bad = []
    for r in ROWS:
        text = disassemble(r["w"], r["pc"])
        if text.startswith(".word") or assemble_statement(text, r["pc"]) != r["w"]:
            bad.append((r["source"], text))
    assert bad == []


@pytest.mark.parametrize("source, ti", [
    ("mpyf3 r0, r1", "MPYF3 r0, r1, r1"),
    ("absf R0", "ABSF R0, R0"),
    ("ldfC R0", "LDFC R0, R0"),
    ("pushf F0", "PUSHF R0"),
    ("ldil R0,R0", "LDILT R0, R0"),
    ("addf R2, R1, R0", "ADDF3 R2, R1, R0"),
    ("addf *+AR0(1), R0", "ADDF *+AR0(1), R0"),
    ("addf *+AR0(1), R0 || stf R1, *+AR1(1)", "ADDF3 *+AR0(1), R0, R0 || STF R1, *+AR1(1)"),
    ("stf1 R1, *AR1 || stf2 R0, *AR0", "STF R0, *AR0 || STF R1, *AR1"),
    ("ldf *AR0,R0 &|| ldf *AR0,R2", "LDF *AR0, R0 || LDF *AR0, R2"),
])
def test_normalise(source, ti):
    """The rules rewrite only what binutils alone accepts (a 2-operand ADDF stays ADDF)."""
    assert normalise(source) == ti


@pytest.mark.parametrize("table, key, field, value, expect", [
    (enc.GENERAL, "ADDF", "opcode", 0x04, "addf"),
    (enc.CONDITIONS, "GT", None, 0x0A, "gt"),
    (enc.STORE_PARALLEL, "MPYF3", "opcode", 16, "mpyf"),
])
def test_replay_finds_a_planted_fault(monkeypatch, table, key, field, value, expect):
    """The oracle has teeth: one wrong opcode or condition code makes rows mismatch."""
    planted = dataclasses.replace(table[key], **{field: value}) if field else value
    monkeypatch.setitem(table, key, planted)
    _, bad = replay()
    assert bad
    assert all(expect in source.lower() for source, _, _ in bad)
