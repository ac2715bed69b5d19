"""The one table of TMS320C3x cycle costs, and counts -> cycles.

No other file in rotorfdi writes a cycle number (docs/design.md "Cycle counting").  dsp counts the
primitives a kernel executes by mnemonic; this module prices them.  Costs are for operands in
on-chip RAM or cache with no pipeline conflicts (docs/reference/c3x.md §7.2); external-memory wait
states and register-group stalls are separate, named charges.  Each entry's number and the
SPRU031 section it comes from (or "model choice") are tabled in docs/reference/c3x.md §7.2;
tests/test_cycles.py holds the two equal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["OpCost", "OP_COSTS", "CLOCKS", "cycles_of", "UnknownMnemonic"]


@dataclass(frozen=True)
class OpCost:
    """Cycles of one instruction and where the number comes from."""

    cycles: int
    source: str


_ONE = "TI SPRU031 ch. 13, single-cycle class (docs/reference/c3x.md §7.2)"
OP_COSTS: dict[str, OpCost] = {
    **{m: OpCost(1, _ONE) for m in (
        "LDF", "LDI", "STF", "STI", "ADDF", "SUBF", "MPYF", "CMPF", "NEGF", "ABSF", "FIX",
        "FLOAT", "NORM", "RND", "LDFcond", "LDIcond", "PUSH", "POP", "PUSHF", "POPF", "NOP",
        "ADDI", "SUBI", "MPYI", "CMPI", "ASH", "LSH", "AND", "OR", "XOR", "NEGI", "ABSI",
        "ADDC", "SUBB", "NEGB", "TSTB")},
    "MPYF||ADDF": OpCost(1, "TI SPRU031 ch. 13, parallel MPYF3||ADDF3"),
    # More parallel instruction words (one word, 1 cycle; docs/reference/c3x.md §7.2): the
    # forms the modelled schedule (firmware_model.schedule) and the hand-counted bound
    # (firmware_model.lower_bound) issue.  FIX pairs with an integer store: FIX || STI.
    **{m: OpCost(1, "TI SPRU031 ch. 13, parallel instruction (docs/reference/c3x.md §7.2)")
       for m in (
        "MPYF||SUBF", "MPYF||STF", "ADDF||STF", "SUBF||STF", "FLOAT||STF", "FIX||STI",
        "ABSF||STF", "NEGF||STF", "LDF||STF", "ADDI||STI", "SUBI||STI", "STF||STF",
        "STI||STI", "LDF||LDF", "LDI||LDI", "LDI||STI", "AND||STI", "OR||STI", "NEGI||STI")},
    "B": OpCost(4, "TI SPRU031 §7.2, standard branch (pipeline flush)"),
    "Bcond": OpCost(4, "TI SPRU031 §7.2 / 13-79"),
    "BD": OpCost(1, "TI SPRU031 §7.2, delayed branch (+3 slot instructions counted separately)"),
    "DBcondD": OpCost(1, "TI SPRU031 §7.2, delayed decrement-and-branch"),
    "CALL": OpCost(4, "TI SPRU031 §7.3"),
    "CALLcond": OpCost(5, "TI SPRU031 §7.3"),
    "RETS": OpCost(4, "TI SPRU031 §7.2 (returns are standard-branch class)"),
    "RETI": OpCost(4, "TI SPRU031 §7.2"),
    "RPTS": OpCost(4, "TI SPRU031 §7.1, setup; 0 per iteration"),
    "RPTB": OpCost(4, "TI SPRU031 §7.1, setup; 0 per iteration"),
    "TRAP": OpCost(5, "TI SPRU031 §7.3 / 13-243"),
    # Named external-bus charges, model choices (docs/reference/c3x.md §7.4: TI's figures for
    # the C32 were not available): read = 1 + w per transfer, write = 2 + w per transfer; a
    # 32-bit word from 8/16-bit memory takes 4/2 transfers.
    "WAIT": OpCost(1, "model choice (docs/reference/c3x.md §7.4): one wait state of one transfer"),
    "XWRITE": OpCost(1, "model choice (docs/reference/c3x.md §7.4): an external write takes 2 "
                        "cycles, 1 more than on chip"),
    "XBUS": OpCost(1, "model choice (docs/reference/c3x.md §7.4): one more bus transfer "
                      "(physical width < 32)"),
}

# Instruction clock per part: H1 = CLKIN / 2 (docs/reference/c3x.md §7.1).
CLOCKS = {40: 20_000_000, 50: 25_000_000, 60: 30_000_000}


class UnknownMnemonic(KeyError):
    """A count names an instruction the cost table does not price."""


def cycles_of(counts: Mapping[str, int]) -> int:
    """Total cycles of an instruction mix (on-chip operands, no conflicts)."""
    missing = sorted(set(counts) - set(OP_COSTS))
    if missing:
        raise UnknownMnemonic(f"no cycle cost for {', '.join(missing)} (firmware_model/cycles.py)")
    return sum(OP_COSTS[m].cycles * n for m, n in counts.items())
