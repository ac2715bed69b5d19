"""Hand-counted lower bounds (firmware_model.lower_bound): by hand, against real runs, in --json."""

import json
from dataclasses import replace

import numpy as np
import pytest

from firmware_model import untraced_streams
from firmware_model.cycles import OP_COSTS, cycles_of
from firmware_model.loader import load_tables
from firmware_model.lower_bound import KERNELS, kernel_bounds, table_bounds
from firmware_model.memmap import C32_MAP, c32_map
from firmware_model.schedule import ONCHIP, schedule
from firmware_model.tables import FeatureSelection, InputScaling
from firmware_model.target import Target, TargetConfig
from host import cli
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import write_recording
from host.sim import simulate

from small_network import small_net as _net


def test_small_configuration_by_hand():
    """CT, SVF order 3 (ZOH), lambda 1, no trace bound; SONFIN n=2, M=4, R=2, O=2, T=1.

    Counted here from the schedule the module documents, not from its code:
      split  = PUSHF POP ASH AND PUSH POPF (v = m 2^e)                                  = 6
      scale2 = 2 CMPI (n's range) + LSH + STI + MPYF (the word a memory operand)        = 5
      recip  = ABSF 1 + split 6 + linear seed 2 + 2^-e (NEGI + scale2) 6 + 3 Newton
               steps x 3 + checks (NEGF, one CMPF for sign and zero, 2 LDFcond) 4        = 28
      rsqrt  = split 6 + odd exponent (AND, MPYF, LDFcond) 3 + e/2 (SUBI, ASH) 2 +
               linear seed 2 + 2^-e/2 (NEGI + scale2) 6 + v/2 1 + 4 steps x 4 +
               zero (CMPF, LDFcond) 2                                                   = 38
      sqrt   = rsqrt + MPYF (rsqrt's zero check is sqrt's)                              = 39
      exp    = MPYF FIX FLOAT 3 + reduction 3 + Horner 9 x 2 + 2^n (scale2) 5          = 29
      sincos = turns 8 + quarter turn 4 + 2 x (fold 6 + t^2 1 + Horner 5 x 2 + x t 1)  = 48
    """
    recip, rsqrt, sqrt, exp, sincos = 28, 38, 39, 29, 48
    cfg = replace(default_config("ct", window=32, orders=False), svf_order=3, svf_method="zoh",
                  lam=1.0, trace_max=0.0, speed_unit=1.0, rls_form="conventional")
    b = kernel_bounds(cfg, _net(2, 2, terms=1))
    got = {k: v.cycles for k, v in b.items()}
    # chain: forcing 7 MPYF + 2 ADDF -> 2 pairs + 5 lone = 7; sin/cos 48;
    #   4 SVFs, each straight rows (m = 3 is at most MAX_SVF_ORDER: code per order):
    #   12 MPYF, 9 ADDF, 3 stores -> 9 pairs + 3 MPYF||STF = 12;
    #   2 RLS d=4, T=10: MPYF 4+16+4+4+4+10 = 42, ADDF 4+12+4+4+10 = 34, stores 1+4+4+10 = 19:
    #   34 pairs + 8 lone MPYF (8 stores in their slots) + 11 stores two a word (6) = 48,
    #   + 14 RND + CMPF + LDFcond + recip = 48 + 16 + 28 = 92.
    assert got["chain"] == 7 + sincos + 4 * 12 + 2 * 92 == 287
    # the UD form, d = 4: MPYF eps 4 + f 6 + g 4 + alpha 4 + D 7 + mu 3 + U, k 12 + theta 8
    #   = 48, ADDF 4 + 6 + 4 + 12 + 4 = 30, stores 1 + 3 + 12 + 4 + 4 + 4 = 28 -> 30 pairs +
    #   18 MPYF||STF + 3 NEGF||STF + 7 stores (4 words) = 55, + 14 RND + 4 recip = 181.
    ud = kernel_bounds(replace(cfg, rls_form="ud"))["chain"].cycles
    assert ud == 7 + sincos + 4 * 12 + 2 * 181 == 465
    # keyphasor: 8 MPYF, 9 ADDF -> 8 pairs + 1 lone ADDF (1 store) + 8 stores (4 words) = 13,
    #   + 7 CMPF + 9 LDFcond + 2 recip.
    assert got["keyphasor"] == 13 + 16 + 2 * recip == 85
    # coefficients: 15 MPYF, 3 ADDF -> 3 pairs + 12 lone MPYF (7 stores) + 2 ABSF = 17.
    assert got["coefficients"] == 17 + 2 * rsqrt + 2 * sqrt == 171
    # window, C = 5: 15 MPYF, 25 ADDF -> 15 pairs + 10 lone ADDF (10 stores) + ADDI (the
    #   11th store) + FLOAT = 27, + 10 RND + recip.
    assert got["window"] == 27 + 10 + recip == 65
    # window_finish, C = 5: 5 MPYF (5 stores) + 11 stores (6 words) + 5 CMPF + 5 LDFcond.
    assert got["window_finish"] == 5 + 6 + 10 + 5 * sqrt == 216
    # sonfin: 4 RPTB (scaling, memberships, rules -- n = 2: no inner loop --, firing) = 16;
    #   scaling 2 pairs + 2 stores in one word = 3; memberships 8 MPYF 4 ADDF -> 4 pairs +
    #   4 lone (4 stores) = 8; rules (n = 2: one ADDF each, no RPTS) 2 + 2 CMPF + 2 LDFcond = 6;
    #   firing 4 ADDF (2 stores) + 2 CMPF + 2 LDFcond + 2 exp = 8 + 58; recip 28;
    #   outputs: a term, so one RPTB per output (8) inside a DBcondD loop (LDI + 2 DBcondD =
    #   3: RPTBs do not nest); MPYF 2*2+1+2 = 7, ADDF 4-2+1 = 3 -> 3 pairs + 4 lone (2
    #   stores) = 7; argmax CMPF, LDFcond, LDIcond = 3.
    assert got["sonfin"] == 16 + 3 + 8 + 6 + 8 + 2 * exp + recip + 3 + 8 + 7 + 3 == 148
    assert got["isr"] == 5 + 4 + 16 + 32 == 57
    # adc: 2 LDI from IOSTRB, each read 1 + w cycles (docs/reference/c3x.md §7.4; the card's
    #   w = 1): 2 x 2.
    # photo_isr: TRAP 5, PUSH ST, DP, AR0, LDI DP, timer 1, DP, 1, STI latch and flag, three
    #   POPs, RETI 4: 5 + 3 + 4 + 2 + 3 + 4.
    assert got["acquire"] == 9 and got["adc"] == 2 * 2 and got["photo_isr"] == 21
    # decision (hardware front end: the rail rule; no signal lanes: no flat rule): stores run,
    #   alarm, flag, 2 rail counts = 5 in the slots of ADDI, AND, NEGI and the 2 ORs
    #   (ADDI||STI, AND||STI, NEGI||STI, 2 OR||STI), 2 LDI presets alone, 3 + 2 CMPI,
    #   4 + 2 LDIcond: 5 + 2 + 5 + 6.
    # hostlink: 4 header + 2 scores + 2 features to the FIFO on IOSTRB, each write 2 + w = 3.
    assert got["decision"] == 5 + 2 + 5 + 6 == 18 and got["hostlink"] == (4 + 2 + 2) * 3
    # the I/O bus cycles follow the wait states: w = 0 -> 1 a read, 2 a write; w = 3 -> 4, 5
    for w, read, write in ((0, 1, 2), (3, 4, 5)):
        io = kernel_bounds(cfg, _net(2, 2, terms=1), iostrb_wait=w)
        assert io["adc"].cycles == 2 * read and io["hostlink"].cycles == 8 * write
    # rails: LDI||LDI presets, 4 CMPI, 4 LDIcond, 2 ADDI||STI.
    assert got["rails"] == 1 + 4 + 4 + 2 == 11
    # the bound's mixes are priced by the one cycle table
    assert all(set(v.mix) <= set(OP_COSTS) and v.cycles == cycles_of(v.mix) for v in b.values())
    # with the orders (1X, 2X: harmonics 1-4 of phi, P = 8 + 2 x 5 = 18 mean-only lanes) and
    # the amplitudes' least-squares fit:
    o = {k: v.cycles for k, v in kernel_bounds(replace(cfg, orders=True, n_features=14)).items()}
    # window: MPYF 15 + 18, ADDF 25 + 36, stores 10 + 18 + 1 -> 33 pairs + 28 ADDF||STF +
    #   ADDI||STI + FLOAT = 63, + 28 RND + CMPI (the first-sample flag of the DC references) +
    #   recip.
    assert o["window"] == 63 + 28 + 1 + recip == 120
    # orders: 3 harmonics by angle addition (12 MPYF, 6 ADDF/SUBF), per probe the DC reference
    #   (ADDF, LDFcond, store), y' (SUBF), 4 products (MPYF): MPYF 20, ADDF 10, stores 2 + 8 + 10
    #   -> 10 pairs + 10 MPYF||STF + 5 STF||STF = 25, + 2 LDFcond; sin/cos of phi are the
    #   chain's, restored as 40-bit registers: LDF||LDF, LDI||LDI = 2 (no sin/cos).
    assert o["orders"] == 25 + 2 + 2 == 29
    # the chain keeps them for the orders: STF||STF, STI||STI = 2 more words.
    assert o["chain"] == got["chain"] + 2
    # amplitudes, D = 4: the centred Gram's 10 entries (2 MPYF, 1 SUBF, a pair ADDF but for
    #   the 2 cos-sin entries of one order: 20, 18); Cholesky: pivots 6 MPYF + 6 SUBF, L's 6
    #   entries 4 + 4 and 6 MPYF by 1/L_jj, 10 stores; per probe the right-hand side 4 + 4,
    #   forward and back 6 + 6 and 4 MPYF each way, 8 stores; 4 amplitudes 8 MPYF, 4 ADDF, 4
    #   stores; 18 means cleared: MPYF 20 + 16 + 48 + 8 = 92, ADDF 18 + 10 + 32 + 4 = 64,
    #   stores 10 + 16 + 4 + 18 = 48 -> 64 pairs + 28 MPYF||STF + 10 STF||STF = 102, + 8 CMPF
    #   and 12 LDFcond (the pivot and amplitude floors), 4 rsqrt, 4 sqrt.
    assert o["amplitudes"] == 102 + 8 + 12 + 4 * rsqrt + 4 * sqrt == 430



def test_external_placement_by_hand():
    """The configuration above, SONFIN n=2, M=4, R=2, O=2, T=1 (on chip: 148), with its arrays
    in external SRAM (STRB0, 32-bit, w wait states), counted from docs/reference/c3x.md
    §7.3-§7.4, not from the module's code: an external operand folds into nothing and pairs
    with nothing, a read costs 1 + w cycles, a write 2 + w.

      tables external: every table word read once, an LDF of its own: offset 2 + scale 2 +
        c 4 + 1/w 4 + a0 2 x 2 + 1 term = 17 LDF, each 1 + w: 148 + 17 (1 + w);
      scratch external: its 12 stores (x_s 2, q 4, s 2, F' 2, y 2), on chip in 11 words
        (scaling STF||STF, memberships 4 MPYF||STF, rules 2 and firing 2 ADDF||STF, outputs
        2 MPYF||STF), become the 10 ops alone + 12 STF: 11 words more; with the 2^n words of
        the 2 exp and the recip (3 STI, words of their own already) each write's bus cycles
        beyond its word, 1 + w: 148 + 11 + 15 (1 + w);
      window_finish, C = 5, home 'window' external: 5 MPYF||STF + 6 STF||STF (11 stores)
        become 5 MPYF + 16 STF, each store 2 + w, and the 5 sqrt's 2^n words (STI) 1 + w
        more each: 216 - 11 + 5 + 16 (2 + w) + 5 (1 + w) = 247 + 21 w;
      isr, the stack external: the 16 saves and restores of R0-R7 issue alone (32 words for
        16), 16 PUSH + 16 saves written at 2 + w, 16 POP + 16 restores read at 1 + w:
        5 + 4 + 32 + 32 + 32 (1 + w) + 32 w = 105 + 64 w.
    """
    cfg = replace(default_config("ct", window=32, orders=False), svf_order=3, svf_method="zoh",
                  lam=1.0, trace_max=0.0, speed_unit=1.0, rls_form="conventional")
    net = _net(2, 2, terms=1)
    for w in (0, 2):
        strb0 = next(r for r in c32_map(strb0_wait=w) if r.name == "STRB0")
        on = kernel_bounds(cfg, net)
        tab = kernel_bounds(cfg, net, placement={"sonfin_tables": strb0})
        scr = kernel_bounds(cfg, net, placement={"sonfin_scratch": strb0})
        both = kernel_bounds(cfg, net, placement={"sonfin_tables": strb0,
                                                   "sonfin_scratch": strb0})
        assert on["sonfin"].cycles == 148
        assert tab["sonfin"].cycles == 148 + 17 * (1 + w)
        assert scr["sonfin"].cycles == 148 + 11 + 15 * (1 + w)
        assert both["sonfin"].cycles == 148 + 17 * (1 + w) + 11 + 15 * (1 + w)
        # the tables' placement moves only the recall
        assert {k: v.cycles for k, v in tab.items() if k != "sonfin"} == \
            {k: v.cycles for k, v in on.items() if k != "sonfin"}
        win = kernel_bounds(cfg, net, placement={"window": strb0})
        assert win["window_finish"].cycles == 247 + 21 * w
        stack = kernel_bounds(cfg, net, placement={"stack": strb0})
        assert stack["isr"].cycles == 105 + 64 * w
        # an on-chip region anywhere is the on-chip bound
        ram = next(r for r in C32_MAP if r.name == "RAM1")
        assert {k: v.cycles for k, v in kernel_bounds(
            cfg, net, placement=dict.fromkeys(("sonfin_tables", "window", "stack"), ram)
        ).items()} == {k: v.cycles for k, v in on.items()}


def test_configuration_changes_move_the_bound():
    base = replace(default_config("ct", window=32), lam=1.0, trace_max=0.0, svf_order=4,
                   rls_form="conventional")
    b = kernel_bounds(base)
    assert "sonfin" not in b and "coefficients" in b
    # lambda < 1: one more MPYF per P entry (10 per RLS, 2 RLS), paired with ADDFs already
    # outnumbered -> +20 words at most, at least 10
    lam = kernel_bounds(replace(base, lam=0.99))["chain"].cycles - b["chain"].cycles
    assert 10 <= lam <= 20
    # a trace bound: d - 1 ADDF and a CMPF per RLS
    assert kernel_bounds(replace(base, trace_max=1e6))["chain"].cycles > b["chain"].cycles
    # a first-order-hold SVF adds the output rows: 4 x (20 MPYF, 16 ADDF, 4 stores) =
    # 4 x (16 pairs + 4 MPYF||STF)
    foh = kernel_bounds(replace(base, svf_method="foh"))["chain"].cycles - b["chain"].cycles
    assert foh == 4 * 20
    dt = kernel_bounds(default_config("dt", window=32))
    assert "coefficients" not in dt and dt["window"].cycles > b["window"].cycles
    assert "adc" not in kernel_bounds(base, frontend="ideal")
    wide = kernel_bounds(base, _net(3, 4, lt=True))["sonfin"].cycles
    assert wide > kernel_bounds(base, _net(3, 4))["sonfin"].cycles
    assert set(kernel_bounds(default_config("dt", window=32), _net(2, 2))) == \
        set(KERNELS) - {"coefficients"}


def _image(model, net, fmt="c3x"):
    cfg = default_config(model, window=64)
    idx = tuple(range(0, 2 * net.n_inputs, 2))
    sel = FeatureSelection(idx, tuple(feature_names(model)[i] for i in idx))
    n = net.n_inputs
    return export_tables(net, config=cfg, selection=sel,
                         scaling=InputScaling(np.zeros(n), np.ones(n)), number_format=fmt)


@pytest.fixture(scope="module")
def recs():
    return [simulate("rotor-kit", c, seconds=2.0, seed=3) for c in ("normal", "looseness")]


@pytest.mark.parametrize("model", ["ct", "dt"])
@pytest.mark.parametrize("card", [{}, {"placement": "external"},
                                  {"placement": "external", "wait_states": 2},
                                  {"pin": {"sonfin_tables": "STRB0"}, "wait_states": 1}],
                         ids=["onchip", "external", "external-w2", "tables-strb0-w1"])
def test_bound_is_at_most_every_measured_call(recs, model, card):
    """The honest test: on a real c3x run every kernel's fewest cycles per call is at least its
    hand-counted bound for the run's placement (on chip; every array in external SRAM, at 0
    and 2 wait states; only the SONFIN tables there), with and without terms."""
    net = _net(3, 4, terms=5, lt=model == "dt")
    image = _image(model, net)
    target = Target(TargetConfig(fmt="c3x", settle_s=0.5, **card))
    status = target.boot(image)
    assert status.loaded, status.reason
    trace = target.run(recs)
    bounds = table_bounds(status.tables, placements=trace.placements, regions=target.regions)
    assert set(trace.kernels) == set(bounds)
    external = trace_region(trace, "sonfin_tables") == "STRB0"
    assert external == bool(card)
    if external:           # the bound follows the placement: above the on-chip one
        assert bounds["sonfin"].cycles > table_bounds(status.tables)["sonfin"].cycles
    for k, stats in trace.kernels.items():
        assert stats.calls > 0
        assert 0 < bounds[k].cycles <= stats.min, (k, bounds[k].cycles, stats.min)


def test_json_and_text_show_the_bound(recs, tmp_path, capsys):
    net = _net(2, 3)
    tables = tmp_path / "t.bin"
    tables.write_bytes(_image("ct", net))
    rec = write_recording(recs[0], tmp_path / "r.csv")
    assert cli.main(["run", "--tables", str(tables), str(rec), "--settle", "0.5",
                     "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    want = table_bounds(load_tables(tables.read_bytes()))
    for k, v in s["cycles"]["per_kernel"].items():
        assert set(v) == {"calls", "min", "mean", "max", "lower_bound"}
        assert v["lower_bound"] == want[k].cycles <= v["min"]
    assert cli.main(["run", "--tables", str(tables), str(rec), "--settle", "0.5"]) == 0
    out = capsys.readouterr().out
    assert f"bound {want['chain'].cycles:6d}" in out
    # the run's placement: with --placement external the bound is the external one
    assert cli.main(["run", "--tables", str(tables), str(rec), "--settle", "0.5",
                     "--placement", "external", "--wait-states", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    strb0 = next(r for r in c32_map(strb0_wait=1) if r.name == "STRB0")
    t = load_tables(tables.read_bytes())
    ext = kernel_bounds(t.config, t.network, input_asinh=t.scaling.asinh,
                        placement=dict.fromkeys(s["memory"]["placements"], strb0))
    got = {k: v["lower_bound"] for k, v in s["cycles"]["per_kernel"].items()}
    assert got == {k: ext[k].cycles for k in got} and got["sonfin"] > want["sonfin"].cycles




@pytest.mark.parametrize("model", ["ct", "dt"])
def test_modelled_cycles_are_within_1_3_of_the_bound(recs, model):
    """Modelled <= 1.3 x bound (issue 14) for every kernel.  The SONFIN tables of this small
    network sit on chip.  (Until 2026-12-18 the bound's elementary routines left out the
    firmware's exponent split, 2^n scaling and range checks, 8-11 words each, and looped the
    SVF rows the schedule issues straight: keyphasor, coefficients, window_finish, amplitudes
    and the DT chain stood at 1.3-1.5 for that, not for their schedules.)"""
    net = _net(3, 4, terms=5, lt=model == "dt")
    target = Target(TargetConfig(fmt="c3x", settle_s=0.5))
    status = target.boot(_image(model, net))
    trace = target.run(recs)
    assert trace_region(trace, "sonfin_tables") != "STRB0"
    bounds = table_bounds(status.tables)
    ratio = {k: s.mean / bounds[k].cycles for k, s in trace.kernels.items()}
    assert max(ratio.values()) <= 1.3, ratio


def trace_region(trace, array):
    """The region ``array`` was placed in."""
    return next(p.region for p in trace.placements if p.name == array)


@pytest.mark.parametrize("wait", [0, 2])
def test_io_kernels_are_their_bus_cycles(recs, wait):
    """The ADC reads and the FIFO writes sit on IOSTRB: at w wait states each read costs 1 + w,
    each write 2 + w (docs/reference/c3x.md §7.4), in the bound as in the run -- no schedule
    shortens them, so the two are equal at any w.  The fixed sequences are priced by their
    schedules: acquire 10 words (tests/test_schedule.py, by hand), the decision its stream's."""
    net = _net(3, 4, terms=5)
    target = Target(TargetConfig(fmt="c3x", settle_s=0.5, iostrb_wait_states=wait))
    status = target.boot(_image("ct", net))
    trace = target.run(recs[:1])
    bounds = table_bounds(status.tables, iostrb_wait=wait)
    record = 4 + net.n_outputs + net.n_inputs
    assert bounds["adc"].cycles == 2 * (1 + wait) and bounds["hostlink"].cycles == \
        record * (2 + wait)
    for k in ("adc", "hostlink"):
        assert trace.kernels[k].min == trace.kernels[k].max == bounds[k].cycles, k
    assert trace.kernels["acquire"].min == trace.kernels["acquire"].max == 10
    cfg = status.tables.config
    want = schedule(untraced_streams.decision(ONCHIP, rails=True, flat=cfg.signal)).cycles
    assert trace.kernels["decision"].min == trace.kernels["decision"].max == want
