"""The compiled ISR (firmware_model.compiled_isr: one fused tape per sample period, interpreted or
as generated machine code) runs the counting path's kernels: for one stream its run equals the
sample-by-sample replay record for record and cycle for cycle, in every compiled format, with
RLS resets, a keyphasor dropout and window ends inside and across blocks.

Exact equality is the right tolerance: both run the same kernels on the same words in the same
format (the compiled tapes are traced from the kernels' own code, dsp/trace/tracer.py), and the
cycle counts are the same instruction mixes priced by the same Ledger.  Small blocks make windows,
the settling time and a keyphasor dropout straddle block boundaries.  The c3x machine code of
the ISR tapes (CT, DT, the conventional RLS's safeguard path) takes numba two to four minutes a
tape to compile: `rotorfdi bench engines` holds it (with every other format) on the paper's
pipeline.
"""

import functools
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import firmware_model.target as target_module
from firmware_model.compiled_isr import CompiledIsr, compiled_formats
from firmware_model.loader import load_tables
from firmware_model.program import Firmware
from firmware_model.target import Target, TargetConfig
from host.features import default_config
from host.sim import simulate
from host.train import export, train

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")


@functools.cache
def _tables(model: str):
    recs = [simulate("rotor-kit", c, seconds=4.0, seed=8) for c in CONDITIONS]
    cfg = default_config(model, window=100)
    return load_tables(export(train(recs, cfg, seed=0, epochs=2), "c3x"))


@pytest.fixture(scope="module", params=["ct", "dt"])
def tables(request):
    return _tables(request.param)


@pytest.fixture(scope="module")
def recording():
    """4.5 s of imbalance with the photo switch blind from 2.0 to 2.6 s (a dropout)."""
    rec = simulate("rotor-kit", "imbalance", seconds=4.5, seed=9, restart=1)
    kp = rec.keyphasor
    return replace(rec, keyphasor=kp[(kp < 2.0) | (kp > 2.6)])


def _run(tables, rec, fmt, engine, block=None, monkeypatch=None):
    if block is not None:
        monkeypatch.setattr(target_module, "BLOCK_SAMPLES", block)
    target = Target(TargetConfig(fmt=fmt, settle_s=0.73, engine=engine))
    target.boot(tables)
    return target.run([rec])


# every model, format and engine but the c3x machine code (2-3.5 min of numba compile a model
# on 2 cores), which `rotorfdi bench engines` holds to the counting path; the c3x generated code
# itself is tests/test_trace.py's (on the kernels' tapes)
EQUIVALENCE = [(m, f, e) for m in ("ct", "dt") for f in ("c3x", "float64", "ieee32")
               for e in ("interp", "codegen") if (f, e) != ("c3x", "codegen")]


@pytest.mark.parametrize("model,fmt,engine", EQUIVALENCE)
def test_compiled_run_equals_counting_run(model, recording, fmt, engine, monkeypatch):
    tables = _tables(model)
    want = _run(tables, recording, fmt, "counting")
    got = _run(tables, recording, fmt, engine, block=137, monkeypatch=monkeypatch)
    assert len(got.windows) == len(want.windows) == (900 - 146) // 100
    assert got.windows == want.windows                  # features, scores, decision, cycles
    assert got.kernels == want.kernels                  # calls, min, max, total per kernel
    assert got.isr == want.isr and got.events == want.events
    assert got.memory == want.memory and got.mnemonics == want.mnemonics
    assert want.events["keyphasor_dropouts"] >= 1      # the dropout is exercised


@pytest.fixture(scope="module")
def conventional_dt():
    """DT tables on the conventional RLS: its den <= 0 safeguard fires on this recording (the
    UD form needs none).  The pipeline is kept small -- the paper's coefficients alone, no
    forcing lags -- because each safeguard is a path of its own and the generated code writes
    the rest of the sample once per path: with the lags, the orders and the signal lanes the
    c3x tape's source is 385 kB and numba took 7.5 min to compile it (446 s, the suite's
    longest item), this one 156 kB and about 1 min, with the same four paths."""
    recs = [simulate("rotor-kit", c, seconds=4.0, seed=8) for c in CONDITIONS]
    cfg = default_config("dt", window=100, rls_form="conventional", orders=False)
    return load_tables(export(train(recs, cfg, seed=0, epochs=2), "c3x"))


@pytest.fixture(scope="module")
def bouncing(recording):
    """The recording with a bouncing photo-switch edge before the keyphasor is valid: two
    edges 10 us either side of the sample instant 10 ms after t0, so the second is taken as a
    20 us revolution (the glitch filter arms after three pulses) and the forcing regressors
    jump by ~10^7: the conventional RLS loses its den > 0 in c3x and ieee32."""
    tk = recording.t0 + 2 / recording.fs
    kp = np.sort(np.concatenate([recording.keyphasor, [tk - 1e-5, tk + 1e-5]]))
    return replace(recording, keyphasor=kp)


# the safeguard in c3x machine code (~2 min of numba compile): `rotorfdi bench engines`
@pytest.mark.parametrize("fmt,engine", [("c3x", "interp"), ("ieee32", "interp"),
                                        ("ieee32", "codegen")])
def test_a_guard_path_is_priced_as_its_own(conventional_dt, bouncing, fmt, engine,
                                           monkeypatch):
    """An RLS safeguard (den <= 0) is a path of its own on the tape: the chain's max cycles
    then exceed its min, and the whole run (records, every kernel, the ISR) still equals the
    counting path's -- in the fused tape the coefficients and the window follow the reset
    path.  (float64 does not take the safeguard on this recording: its den stays positive.)"""
    want = _run(conventional_dt, bouncing, fmt, "counting")
    got = _run(conventional_dt, bouncing, fmt, engine, block=500, monkeypatch=monkeypatch)
    assert want.events.get("rls_bad_denominators", 0) > 0, \
        "the fixture no longer takes the RLS safeguard: pick another"
    chain = got.kernels["chain"]
    assert chain.max > chain.min and chain == want.kernels["chain"]
    assert got.windows == want.windows and got.events == want.events
    assert got.kernels == want.kernels and got.isr == want.isr


# the c3x machine code (2-3.5 min of numba compile) is `rotorfdi bench engines`'s; the batch's
# split over the cores (dsp.trace.interp._by_streams) is the same call in either engine
@pytest.mark.parametrize("tables,engine", [("ct", "interp"), ("dt", "interp")],
                         indirect=["tables"])
def test_a_batch_decides_as_its_streams_alone(tables, recording, engine):
    """Streams in one compiled batch give the records each gives alone (a period's cycles are
    the costliest stream's) -- with c3x's batch cut into one share of the streams per core
    (dsp.trace.interp._by_streams) in either engine."""
    other = simulate("rotor-kit", "misalignment", seconds=4.5, seed=4, restart=2)
    target = Target(TargetConfig(fmt="c3x", settle_s=0.73, engine=engine))
    target.boot(tables)
    both = target.run([recording, other])
    alone = [target.run([r]) for r in (recording, other)]
    for i, trace in enumerate(alone):
        mine = [w for w in both.windows if w.stream == i]
        assert [replace(w, stream=0, cycles=0) for w in mine] == \
               [replace(w, cycles=0) for w in trace.windows]
    assert both.isr.max >= max(t.isr.max for t in alone)


def test_formats_without_a_compiled_executor_are_refused_or_stepped(tables, recording):
    assert "q8.24" not in compiled_formats()
    fw = Firmware(tables.config, fmt="q8.24", batch=1, settle=10, tables=tables)
    with pytest.raises(ValueError, match="q8.24"):
        CompiledIsr(fw)
    auto = Target(TargetConfig(fmt="q8.24", settle_s=0.73))            # auto: counting path
    auto.boot(tables)
    assert len(auto.run([replace(recording, y1=recording.y1[:400], y2=recording.y2[:400],
                                 keyphasor=recording.keyphasor[recording.keyphasor < 2.0])])
               .windows) == (400 - 146) // 100


def test_engine_is_validated():
    with pytest.raises(ValueError, match="engine"):
        TargetConfig(engine="fast")


def test_windows_with_the_keyphasor_lost_are_flagged_by_the_firmware(tables, recording):
    """The firmware's per-window flag (any sample with no pulse for 1.5 periods) names the
    windows the host's independent reading of the pulse times names (host.replay.input_flags),
    on both engines."""
    from host.replay import input_flags
    (flag,) = [f for f in input_flags(recording, "rec", tables.config, 0.73)
               if f["flag"] == "keyphasor_lost"]
    w0, w1 = flag["windows"]
    for engine in ("counting", "interp"):
        trace = _run(tables, recording, "c3x", engine)
        assert {w.window for w in trace.windows if w.keyphasor_lost} == set(range(w0, w1 + 1))


@pytest.fixture(scope="module")
def short_case():
    """Window-of-20 CT tables, a 3.5 s recording with a dropout, and its counting-path run."""
    recs = [simulate("rotor-kit", c, seconds=3.0, seed=5) for c in CONDITIONS]
    tables = load_tables(export(train(recs, default_config("ct", window=20), seed=0, epochs=1),
                                "c3x"))
    rec = simulate("rotor-kit", "looseness", seconds=3.5, seed=6, restart=1)
    kp = rec.keyphasor
    rec = replace(rec, keyphasor=kp[(kp < 1.6) | (kp > 1.9)])
    return tables, rec, _run(tables, rec, "c3x", "counting")


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(block=st.integers(1, 700))
def test_any_block_size_gives_the_counting_run(short_case, block, monkeypatch):
    """Property: whatever the block length (a window split anywhere, several windows in one
    block, blocks shorter than a window), the compiled run is the counting run."""
    tables, rec, want = short_case
    got = _run(tables, rec, "c3x", "interp", block=block, monkeypatch=monkeypatch)
    assert got.windows == want.windows and got.kernels == want.kernels
    assert got.isr == want.isr and got.events == want.events
