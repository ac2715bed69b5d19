"""The cycle table prices every mnemonic the dsp formats count."""

import pytest

from dsp.arith import make_arith
from firmware_model.cycles import OP_COSTS, UnknownMnemonic, cycles_of


@pytest.mark.parametrize("fmt", ["c3x", "ieee32"])
@pytest.mark.parametrize("name", ["recip", "div", "rsqrt", "sqrt", "exp", "sin", "cos", "mac"])
def test_cycles_every_counted_mnemonic_is_priced(fmt, name):
    ar = make_arith(fmt)
    x = ar.const(1.7)
    getattr(ar, name)(*([x] * (3 if name == "mac" else 2 if name == "div" else 1)))
    assert set(ar.counts) <= set(OP_COSTS)
    assert cycles_of(ar.counts) == sum(OP_COSTS[m].cycles * n for m, n in ar.counts.items())


def test_cycles_unknown_mnemonic_names_it():
    with pytest.raises(UnknownMnemonic, match="FROB"):
        cycles_of({"MPYF": 3, "FROB": 1})


def test_cycles_every_entry_cites_a_source():
    assert all(cost.source and cost.cycles >= 1 for cost in OP_COSTS.values())
