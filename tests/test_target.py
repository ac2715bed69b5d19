"""The firmware model end to end: features and recall against the host, cycles, memory, boot."""

from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from dsp.chain import ct_init, ct_step
from dsp.formats import make_arith
from dsp.sonfin import quantize_network, recall_batch
from dsp.sonfin_tables import SonfinNetwork
from dsp.window_stats import window_init, window_step
from firmware_model.accounting import Ledger, expand
from firmware_model.cycles import OP_COSTS
from firmware_model.hostlink import DiagnosisRecord, HostLink
from firmware_model.memmap import C32_MAP, c32_map
from firmware_model.program import ISR_CONTEXT, chain_config
from firmware_model.tables import FdiConfig, FeatureSelection, InputScaling
from firmware_model.target import FirmwareNotLoaded, Target, TargetConfig
from host.exporter import export_tables
from host.features import default_config, extract, feature_names
from host.sim import simulate

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "faulty-bearing", "disturbance")
LABELS = ("normal", "imbalance", "looseness")


def network(n: int, *, constant: int | None = None, seed: int = 0) -> SonfinNetwork:
    """A small SONFIN: one rule per class, random centres; ``constant`` fixes the winner."""
    rng = np.random.default_rng(seed)
    o = r = len(LABELS)
    cons = rng.normal(size=(o, r, 1 + n))
    mask = rng.random((o, r, n)) < 0.5
    if constant is not None:
        cons[:], mask[:] = 0.0, False
        cons[constant, :, 0] = 1.0
    cons[:, :, 1:][~mask] = 0.0
    return SonfinNetwork(mf_input=np.repeat(np.arange(n), r), mf_centre=rng.normal(size=n * r),
                         mf_width=1.0 + rng.random(n * r),
                         rule_mf=np.array([[j * r + i for j in range(n)] for i in range(r)]),
                         consequent=cons, term_mask=mask, labels=LABELS)


def image(cfg: FdiConfig, fmt: str, *, constant=None, alarm_latch=3) -> bytes:
    idx = (0, 2, 8)
    net = network(len(idx), constant=constant)
    sel = FeatureSelection(idx, tuple(feature_names(cfg.model)[i] for i in idx))
    scaling = InputScaling(np.array([150.0, 0.0, 0.2]), np.array([0.1, 100.0, 10.0]))
    return export_tables(net, config=replace(cfg, alarm_latch=alarm_latch), selection=sel,
                         scaling=scaling, number_format=fmt)


def features(trace) -> np.ndarray:
    return np.array([w.features for w in sorted(trace.windows, key=lambda w: (w.stream, w.window))])


@pytest.fixture(scope="module")
def short_recs():
    return [simulate("rotor-kit", c, seconds=1.5, seed=1) for c in ("imbalance", "normal")]


@pytest.fixture(scope="module")
def c3x_run():
    """c3x firmware, hardware front end, tables loaded: 6 conditions x 3 s in one batch."""
    recs = [simulate("rotor-kit", c, seconds=3.0, seed=4) for c in CONDITIONS]
    cfg = default_config(window=64)
    target = Target(TargetConfig(fmt="c3x"))
    assert target.boot(image(cfg, "c3x")).loaded
    return recs, cfg, target.run(recs)


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_float64_firmware_equals_host_features_bit_for_bit(short_recs, model):
    cfg = default_config(model, window=32)
    want = extract(short_recs, cfg, fmt="float64", settle_s=0.5).x
    trace = Target(TargetConfig(fmt="float64", settle_s=0.5)).run(
        short_recs, fdi=cfg)
    assert np.array_equal(features(trace), want)


def test_float64_firmware_recall_equals_host_recall(short_recs):
    cfg = default_config(window=32)
    target = Target(TargetConfig(fmt="float64", settle_s=0.5))
    assert target.boot(image(cfg, "float64")).loaded
    trace = target.run(short_recs)
    t = target.tables
    ar = make_arith("float64")
    words = quantize_network(ar, t.network, offset=t.scaling.offset, scale=t.scaling.scale)
    x = extract(short_recs, cfg, fmt="float64", settle_s=0.5).x[:, list(t.selection.indices)]
    scores, _ = recall_batch(ar, words, x)
    got = sorted(trace.windows, key=lambda w: (w.stream, w.window))
    assert np.array_equal(np.array([w.scores for w in got]), scores)
    assert [w.decision for w in got] == np.argmax(scores, axis=1).tolist()


def test_c3x_firmware_features_are_near_float64(c3x_run):
    # Empirical tolerance, not a derived bound: at constant speed the RLS normal equations are
    # ill-conditioned, so kappa(R) amplifies the per-op bounds of docs/bit_accuracy.md past use;
    # the c3x feature error is held to a small fraction of the features' spread over windows.
    recs, cfg, trace = c3x_run
    want = extract(recs, cfg, fmt="float64").x
    got = features(trace)
    assert got.shape == want.shape
    assert np.all(np.abs(got - want) <= 0.05 * want.std(axis=0))
    omega = [0, 2]                                   # mean(omega01), mean(omega02)
    assert np.all(np.abs(got[:, omega] - want[:, omega]) <= 1e-3 * np.abs(want[:, omega]))


def test_cycles_are_credible_and_inside_every_grades_budget(c3x_run):
    _, _, trace = c3x_run
    k = {name: s for name, s in trace.kernels.items()}
    assert k["isr"].max == 5 + 32 + 32 + 4                # docs/reference/c3x.md §7.5, full context
    assert 2 * 30 <= k["keyphasor"].max <= 300             # two reciprocals (§8: 25-30 each)
    assert 450 <= k["chain"].min <= 2500                   # 4 SVF + 2 RLS d=4 + sin/cos (§8)
    assert k["window_finish"].calls == k["sonfin"].calls == len(trace.windows) // len(CONDITIONS)
    assert trace.isr.max < 100_000 and trace.isr.overruns == 0   # C32-40 budget at 200 Hz
    assert max(w.cycles for w in trace.windows) <= trace.isr.max  # window ends are the worst
    assert set(trace.mnemonics) <= set(OP_COSTS)


def test_memory_report_and_events(c3x_run):
    _, _, trace = c3x_run
    assert trace.memory["RAM0"] + trace.memory["RAM1"] == sum(p.words for p in trace.placements)
    assert trace.memory["STRB0"] == 0
    assert trace.events["adc_clipped"] == 0 and trace.events["keyphasor_dropouts"] == 0


def test_overrun_detected_when_the_rate_is_pushed(short_recs):
    cfg = default_config(window=32)
    runs = {}
    for rate in (200.0, 20_000.0):
        target = Target(TargetConfig(fmt="float64", rate=rate, settle_s=0.5))
        target.boot(image(cfg, "float64"))
        runs[rate] = target.run(short_recs[:1])
    assert runs[200.0].isr.overruns == 0
    assert runs[20_000.0].isr.budget == 1500
    assert runs[20_000.0].isr.overruns >= len(runs[20_000.0].windows) > 0


def _chain_accesses(cfg):
    ar = make_arith("float64")
    st = ct_init(chain_config(cfg), ar=ar, batch=(1,))
    ar.reset_counts()
    ct_step(st, {n: np.ones(1) for n in ("y1", "y2", "phi", "dphi", "ddphi")}, ar=ar)
    c = expand(ar.counts)
    kept = 4 if cfg.orders else 0       # sin phi, cos phi kept for the orders: STF + STI each
    return c["LDF"] + c["LDI"], c["STF"] + c["STI"] + kept


def test_external_state_costs_exactly_its_accesses_times_the_wait_states(short_recs):
    cfg = default_config(window=32)
    chain = {}
    for pin, w in (({}, 0), ({"chain": "STRB0"}, 0), ({"chain": "STRB0"}, 3)):
        t = Target(TargetConfig(fmt="float64", wait_states=w, pin=pin, settle_s=0.5))
        chain[(bool(pin), w)] = t.run(short_recs[:1], fdi=cfg).kernels["chain"].max
    reads, writes = _chain_accesses(cfg)
    # 2-cycle external writes, and the modelled schedule folds and pairs no external operand
    # (firmware_model.schedule; exact counts in tests/test_schedule.py)
    assert chain[(True, 0)] - chain[(False, 0)] > writes
    assert chain[(True, 3)] - chain[(True, 0)] == 3 * (reads + writes)


def test_kernel_cycles_equal_the_sum_of_its_primitives():
    ar = make_arith("c3x")
    st = window_init(n_window=4, ar=ar, batch=(2,))
    ar.reset_counts()
    window_step(st, ar.encode(np.array([1.0, 2.0])), ar=ar)
    by_hand = sum(OP_COSTS[m].cycles * n for m, n in ar.counts.items())   # inline: no CALL
    stack = next(r for r in C32_MAP if r.name == "RAM1")
    assert Ledger({"window": stack}, stack).price("window", ar.counts) == by_hand
    ext = {r.name: r for r in c32_map(strb0_wait=2)}["STRB0"]
    n_mem = ar.counts["LDF"] + ar.counts["STF"] + ar.counts["STI"] + ar.counts["LDI"]
    assert Ledger({"window": ext}, stack).price("window", ar.counts) == \
        by_hand + 2 * n_mem + ar.counts["STF"] + ar.counts["STI"]
    assert sum(OP_COSTS[m].cycles * n for m, n in ISR_CONTEXT.items()) == 73


def test_bad_image_leaves_the_firmware_as_it_was():
    cfg = default_config(window=32)
    good = image(cfg, "c3x")
    target = Target()
    assert target.boot(good).loaded
    loaded = target.tables
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    status = target.boot(bytes(bad), path="tables.bin")
    assert not status.loaded and status.reason.startswith("tables.bin: crc32:")
    assert target.tables is loaded
    with pytest.raises(FirmwareNotLoaded):
        Target().run([])


def test_alarm_latches_after_consecutive_fault_windows(short_recs):
    cfg = default_config(window=16)
    target = Target(TargetConfig(fmt="float64", settle_s=0.5))
    target.boot(image(cfg, "float64", constant=1, alarm_latch=3))
    trace = target.run(short_recs[:1])
    assert {w.label for w in trace.windows} == {"imbalance"}
    assert [w.alarm for w in trace.windows][:4] == [False, False, True, True]


def test_missing_pulses_are_detected(short_recs):
    rec = simulate("rotor-kit", "normal", seconds=1.5, seed=1)
    rec.keyphasor = np.delete(rec.keyphasor, [20, 21, 22])
    cfg = default_config(window=32)
    trace = Target(TargetConfig(fmt="float64", settle_s=0.5)).run([rec], fdi=cfg)
    assert trace.events["keyphasor_dropouts"] == 1
    assert trace.events["keyphasor_lost_samples"] > 0


def test_unequal_lengths_run_as_separate_batches(short_recs):
    cfg = default_config(window=32)
    longer = simulate("rotor-kit", "normal", seconds=2.0, seed=1)
    trace = Target(TargetConfig(fmt="float64", settle_s=0.5)).run(
        [short_recs[0], longer], fdi=cfg, names=["a", "b"])
    per = Counter(w.stream for w in trace.windows)
    assert per == {0: 6, 1: 9} and trace.streams == ("a", "b")


def test_host_link_fifo_drops_and_counts_when_full():
    link = HostLink(depth=1)
    rec = DiagnosisRecord(0, 0, 0.0, None, None, (), (), False, 0)
    assert link.push(rec) and not link.push(rec)
    assert link.dropped == 1 and link.drain() == [rec] and len(link) == 0
