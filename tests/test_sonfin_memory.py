"""The recall's memory operands go to the array they touch (docs/firmware.md "Modelled cycles"):
its table words (memory words folded into the trace's constants) to ``sonfin_tables``, its own
stored words (loads and stores) and its writes' bus cycles to ``sonfin_scratch``, its code's
literal constants (the routines' coefficients) to ``sonfin_constants``; every other kernel to
its one home.

The oracles: the cycles of the code before the change on the same runs (written out below,
measured on 315c77d, where every access was the tables'), the placement the bus charges
follow by docs/reference/c3x.md §7.4 (an external read costs w wait states, a write 1 + w more
than a word), and the hand-counted bound of the run's placement.
"""

from collections import Counter

import numpy as np
import pytest

from dsp.trace.tracer import SIGNATURES
from firmware_model.accounting import Ledger, bus_charges, expand
from firmware_model.isr_tapes import window_ends
from firmware_model.lower_bound import table_bounds
from firmware_model.memmap import c32_map
from firmware_model.program import Firmware
from firmware_model.tables import FeatureSelection, InputScaling
from firmware_model.target import Target, TargetConfig
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.sim import simulate

from small_network import small_net as _net

TABLES_OUT = {"sonfin_tables": "STRB0", "sonfin_scratch": "RAM1", "sonfin_constants": "RAM1"}
LITERALS_OUT = {"sonfin_tables": "STRB0", "sonfin_scratch": "RAM1",
                "sonfin_constants": "STRB0"}
BOTH_OUT = {"sonfin_tables": "STRB0", "sonfin_scratch": "STRB0", "sonfin_constants": "STRB0"}
# sonfin's modelled cycles per call before the change (315c77d), n=3, M=12, R=4, O=2, T=5
# (DT with the linear transform): on chip, and tables and scratch in STRB0 at w = 1.  The
# other kernels did not depend on the recall's placement and do not now (orders and amplitudes
# as the joint least-squares fit of the orders costs them, 2026-12-19: 90 -> 138, 577 -> 1460;
# amplitudes with the band lane's band_rms and kurt, issue 26 item 2: 1460 -> 1646).
BEFORE = {("ct", "onchip"): 291, ("dt", "onchip"): 315,
          ("ct", "both-out"): 713, ("dt", "both-out"): 780}
OTHERS = {"acquire": 10, "adc": 4, "amplitudes": 1646, "decision": 26, "hostlink": 27,
          "isr": 73, "keyphasor": 103, "orders": 138, "photo_isr": 21, "rails": 14}


def _image(model):
    net = _net(3, 4, terms=5, lt=model == "dt")
    cfg = default_config(model, window=64)
    idx = tuple(range(0, 2 * net.n_inputs, 2))
    sel = FeatureSelection(idx, tuple(feature_names(model)[i] for i in idx))
    n = net.n_inputs
    return export_tables(net, config=cfg, selection=sel,
                         scaling=InputScaling(np.zeros(n), np.ones(n)), number_format="c3x")


@pytest.fixture(scope="module")
def recs():
    return [simulate("rotor-kit", "imbalance", seconds=2.0, seed=3)]


_RUNS: dict = {}


def _run(recs, model, pin=None, wait=0):
    """(trace, bounds of its placement, placement of the two arrays) of a c3x run."""
    key = (model, tuple(sorted((pin or {}).items())), wait)
    if key not in _RUNS:
        target = Target(TargetConfig(fmt="c3x", settle_s=0.5, pin=pin or {}, wait_states=wait))
        status = target.boot(_image(model))
        assert status.loaded, status.reason
        trace = target.run(recs)
        bounds = table_bounds(status.tables, placements=trace.placements,
                              regions=target.regions)
        where = {p.name: p.region for p in trace.placements if p.name.startswith("sonfin")}
        _RUNS[key] = trace, bounds, where
    return _RUNS[key]


def _sonfin(trace):
    s = trace.kernels["sonfin"]
    assert s.calls > 0 and s.min == s.max          # data-independent: one mix per call
    return s.min


def _accesses(model):
    """(reads, writes) per recall: its LDF / LDI and STF / STI, from the traced window end."""
    target = Target(TargetConfig(fmt="c3x"))
    tables = target.boot(_image(model)).tables
    fw = Firmware(tables.config, fmt="c3x", batch=1, settle=0, tables=tables)
    counts = expand(window_ends(fw)[0].sections()["sonfin"])
    return counts["LDF"] + counts["LDI"], counts["STF"] + counts["STI"]


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_on_chip_scratch_schedules_below_an_external_one(recs, model):
    """Tables in STRB0: the recall with its scratch on chip (its stored words fold and pair,
    their stores cost no bus cycles) models fewer cycles than with the scratch in STRB0 too,
    at 0 and 1 wait states, and stays at or above the bound of its placement; and more than
    with both on chip (the table words' loads stay external: alone, unfolded)."""
    onchip = _sonfin(_run(recs, model)[0])
    for wait in (0, 1):
        out, out_b, where = _run(recs, model, TABLES_OUT, wait)
        both, _, where_both = _run(recs, model, BOTH_OUT, wait)
        assert where == TABLES_OUT and where_both == BOTH_OUT
        assert onchip < _sonfin(out) < _sonfin(both), (wait, onchip, _sonfin(out), _sonfin(both))
        assert out_b["sonfin"].cycles <= _sonfin(out)
        for k, s in out.kernels.items():
            assert out_b[k].cycles <= s.min, k


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_scratch_writes_cost_no_external_bus(recs, model):
    """One wait state on STRB0 adds 1 cycle per external access (docs/reference/c3x.md §7.4):
    with the scratch on chip the recall's cycles grow by its table-word reads only -- as many
    as the trace marks as memory words (each table word once a call) -- with the scratch
    external too by all its reads and its writes.  The schedules do not depend on w."""
    reads, writes = _accesses(model)
    assert reads > 0 and writes > 0
    path, spans, _ = _recall_path(model)
    table = sum(len(path.word_reads.get(k, ())) for a, b in spans for k in range(a, b))
    assert 0 < table < reads
    on = _sonfin(_run(recs, model, TABLES_OUT, 1)[0]) - _sonfin(_run(recs, model, TABLES_OUT)[0])
    off = _sonfin(_run(recs, model, BOTH_OUT, 1)[0]) - _sonfin(_run(recs, model, BOTH_OUT)[0])
    assert on == table
    assert off == reads + writes


def test_the_ledger_prices_a_kernels_writes_at_its_scratch():
    """Ledger(scratch=...): the writes' bus charges (WAIT, XWRITE, XBUS) at the scratch's
    region, the reads at the home's -- with ``home_reads`` that many, the rest at the
    scratch's; a kernel without scratch as before."""
    regions = {r.name: r for r in c32_map(strb0_wait=2)}
    strb0, ram1, stack = regions["STRB0"], regions["RAM1"], regions["RAM0"]
    counts = Counter(LDF=10, STF=7, STI=2, MPYF=3)
    split = Ledger({"sonfin": strb0, "window": strb0}, stack, scratch={"sonfin": ram1})
    assert split.memory("sonfin", counts) == bus_charges(strb0, 10, 0)
    assert split.memory("sonfin", counts)["XWRITE"] == 0
    assert split.memory("window", counts) == bus_charges(strb0, 10, 9)
    assert split.memory("window", counts)["XWRITE"] == 9
    one = Ledger({"sonfin": strb0}, stack)
    assert one.memory("sonfin", counts) == bus_charges(strb0, 10, 9)
    tables = Ledger({"sonfin": strb0}, stack, scratch={"sonfin": ram1}, home_reads={"sonfin": 4})
    assert tables.memory("sonfin", counts) == bus_charges(strb0, 4, 0) == Counter(WAIT=8)
    both = Ledger({"sonfin": strb0}, stack, scratch={"sonfin": strb0}, home_reads={"sonfin": 4})
    assert both.memory("sonfin", counts) == bus_charges(strb0, 10, 9)


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_on_chip_and_all_external_are_as_before(recs, model):
    """Both arrays on chip (the default placement of this small network), or both in STRB0:
    every kernel's cycles are what they were before the change."""
    for label, pin, wait in (("onchip", None, 0), ("both-out", BOTH_OUT, 1)):
        trace, _, where = _run(recs, model, pin, wait)
        if pin is None:
            assert "STRB0" not in where.values(), where
        assert _sonfin(trace) == BEFORE[model, label]
        got = {k: (s.min, s.max) for k, s in trace.kernels.items() if k in OTHERS}
        assert got == {k: (v, v) for k, v in OTHERS.items()}


def _recall_path(model):
    """The traced window end, its recall's op span and the network."""
    target = Target(TargetConfig(fmt="c3x"))
    tables = target.boot(_image(model)).tables
    fw = Firmware(tables.config, fmt="c3x", batch=1, settle=0, tables=tables)
    path = window_ends(fw)[0]
    return path, path.section_ops()["sonfin"], tables.network


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_the_trace_tells_table_words_from_literal_constants(model):
    """dsp.trace.tracer marks the operands read from memory words (a load of a concrete word): in
    the recall, exactly the table words, each read once per call -- offset and scale (n each),
    the linear transform (n^2), centres and inverse widths (M each), a0 (O R), the present terms
    (T) [docs/firmware.md "Hand-counted lower bounds"] -- and every other constant read is a
    literal of the code; the literals' distinct values are the words of ``sonfin_constants``."""
    path, spans, net = _recall_path(model)
    n, m, r, o = net.n_inputs, len(net.mf_centre), net.n_rules, net.n_outputs
    want = 2 * n + (n * n if net.lt is not None else 0) + 2 * m + o * r + int(net.term_mask.sum())
    words, literals = 0, set()
    for start, end in spans:
        for k in range(start, end):
            _, _, ins, _ = path.ops[k]
            marked = path.word_reads.get(k, ())
            assert all(ins[j] < 0 for j in marked)          # only constants are marked
            words += len(marked)
            literals |= {s for j, s in enumerate(ins) if s < 0 and j not in marked
                         and SIGNATURES[path.ops[k][0]][1][j] == "v"}
    assert words == want
    _, _, where = _run_placed(model)
    assert literals and where["sonfin_constants"] == len(literals)


def _run_placed(model, pin=None):
    trace, bounds, where = _run([simulate("rotor-kit", "imbalance", seconds=2.0, seed=3)],
                                model, pin)
    return trace, bounds, {p.name: p.words for p in trace.placements}


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_literal_constants_on_chip_fold(recs, model):
    """Tables in STRB0: the recall's literal constants on chip fold into their readers
    (exp's and recip's coefficients, read at every rule) and model fewer cycles than with them
    in STRB0 beside the tables (each an LDF of its own at its every read but the first: the
    recall's cycles until 2026-12-18), at or above the bound either way."""
    on, on_b, where = _run(recs, model, TABLES_OUT)
    out, out_b, where_out = _run(recs, model, LITERALS_OUT)
    assert where == TABLES_OUT and where_out == LITERALS_OUT
    assert out_b["sonfin"].cycles <= _sonfin(on) < _sonfin(out)
