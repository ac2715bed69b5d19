"""The cycle table: every entry equals the manual's number written in docs/reference/c3x.md §7.2,
and cycles_of prices instruction mixes as counted by hand."""

import re
from pathlib import Path

import pytest

from dsp.formats import make_arith
from firmware_model.cycles import OP_COSTS, UnknownMnemonic, cycles_of

DOC = Path(__file__).resolve().parents[1] / "docs" / "reference" / "c3x.md"
HEADER = "| op | instruction(s) | cycles | SPRU031 |"


def _doc_table() -> dict[str, tuple[int, str]]:
    """op -> (cycles, source) from the cycle table of docs/reference/c3x.md §7.2."""
    lines = DOC.read_text(encoding="utf-8").splitlines()
    assert lines.count(HEADER) == 1, f"{DOC}: expected one table headed {HEADER!r}"
    rows, i = {}, lines.index(HEADER) + 2                     # skip the |---| line
    while i < len(lines) and lines[i].startswith("|"):
        cells = [c.strip().replace("\\|", "|")
                 for c in re.split(r"(?<!\\)\|", lines[i].strip())[1:-1]]
        assert len(cells) == 4, f"{DOC}:{i + 1}: {len(cells)} cells"
        op = cells[0].strip("`")
        assert op not in rows, f"{DOC}:{i + 1}: {op} twice"
        rows[op] = (int(cells[2]), cells[3])
        i += 1
    return rows


def test_cycles_table_equals_the_documented_manual_numbers():
    doc = _doc_table()
    assert sorted(set(OP_COSTS) - set(doc)) == [], "OP_COSTS entries without a row"
    assert sorted(set(doc) - set(OP_COSTS)) == [], "rows without an OP_COSTS entry"
    wrong = {m: (c.cycles, doc[m][0]) for m, c in OP_COSTS.items() if c.cycles != doc[m][0]}
    assert not wrong, f"OP_COSTS vs docs/reference/c3x.md (model, manual): {wrong}"
    assert all(src.startswith(("ch. 13", "§7.", "model choice")) for _, src in doc.values())


@pytest.mark.parametrize("n", [2, 8, 64])
def test_cycles_dot_product_is_n_plus_6(n):
    """§8's N-term dot product: MPYF3, LDF 0, RPTS N-2 over MPYF3||ADDF3 (N-1 executions), ADDF:
    1 + 1 + 4 + (N - 1) + 1 = N + 6 (SPRU031 §7.1: RPTS 4 once, 0 per repetition)."""
    mix = {"MPYF": 1, "LDF": 1, "RPTS": 1, "MPYF||ADDF": n - 1, "ADDF": 1}
    assert cycles_of(mix) == n + 6


def test_cycles_flow_control_by_hand():
    """A delayed branch with its three slots as NOPs costs what a standard branch does (4,
    §7.2); a call and return 4 + 4; a conditional call 5, a trap and RETI 5 + 4 (§7.3); a
    64-iteration block repeat of 3 single-cycle instructions 4 + 64 * 3."""
    assert cycles_of({"BD": 1, "NOP": 3}) == cycles_of({"B": 1}) == 4
    assert cycles_of({"CALL": 1, "RETS": 1}) == 8
    assert cycles_of({"CALLcond": 1}) == 5
    assert cycles_of({"TRAP": 1, "RETI": 1}) == 9
    assert cycles_of({"RPTB": 1, "LDF": 64, "MPYF": 64, "STF": 64}) == 4 + 64 * 3
    assert cycles_of({}) == 0 and cycles_of({"B": 0, "MPYF": 0}) == 0


def test_cycles_external_accesses_by_hand():
    """Priced as docs/reference/c3x.md §7.4 says: an external read 1 + w, a write 2 + w; a
    32-bit word over a 16-bit bus two transfers.  With w = 2: read 3, write 4, a 16-bit-bus read
    2 transfers * (1 + 2) = 6."""
    assert cycles_of({"LDF": 1, "WAIT": 2}) == 3
    assert cycles_of({"STF": 1, "XWRITE": 1, "WAIT": 2}) == 4
    assert cycles_of({"LDF": 1, "XBUS": 1, "WAIT": 4}) == 6


@pytest.mark.parametrize("fmt", ["c3x", "ieee32"])
@pytest.mark.parametrize("name", ["recip", "div", "rsqrt", "sqrt", "exp", "sin", "cos", "mac"])
def test_cycles_every_counted_mnemonic_is_priced(fmt, name):
    """The elementary routines are straight-line code of single-cycle instructions (no branch,
    call or repeat), so their cycles are their instruction count; a MAC is LDF, MPYF, ADDF: 3."""
    ar = make_arith(fmt)
    x = ar.const(1.7)
    getattr(ar, name)(*([x] * (3 if name == "mac" else 2 if name == "div" else 1)))
    assert set(ar.counts) <= set(OP_COSTS)
    assert cycles_of(ar.counts) == sum(ar.counts.values())
    if name == "mac":
        assert cycles_of(ar.counts) == 3


def test_cycles_unknown_mnemonic_names_it():
    with pytest.raises(UnknownMnemonic, match="FROB"):
        cycles_of({"MPYF": 3, "FROB": 1})


def test_cycles_every_entry_cites_a_source():
    assert all(cost.source and cost.cycles >= 1 for cost in OP_COSTS.values())
