"""firmware_model.run / Target.stream: a long recording in chunks gives the same windows as the
whole recording through Target.run, and the streamed run keeps no records."""

from dataclasses import replace

import numpy as np
import pytest

from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig, run
from host.features import default_config
from host.sim import simulate
from host.train import export, train

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")


@pytest.fixture(scope="module")
def tables():
    recs = [simulate("rotor-kit", c, seconds=4.0, seed=8) for c in CONDITIONS]
    return load_tables(export(train(recs, default_config("ct", window=100), seed=0, epochs=2),
                              "c3x"))


def _chunks(rec, n_chunks):
    """The recording cut into consecutive pieces on its own time base."""
    edges = np.linspace(0, rec.n, n_chunks + 1).astype(int)
    for a, b in zip(edges[:-1], edges[1:]):
        t0 = rec.t0 + a / rec.fs
        # a pulse belongs to the row k whose interval (t_k-1, t_k] holds it
        kp = rec.keyphasor
        inside = (kp > t0 - 1 / rec.fs + 1e-9) & (kp <= rec.t0 + (b - 1) / rec.fs + 1e-9)
        yield replace(rec, t0=t0, y1=rec.y1[a:b], y2=rec.y2[a:b], keyphasor=rec.keyphasor[inside])


@pytest.mark.parametrize("fmt, rtol", [("float64", 1e-9), ("c3x", 0.0)])
def test_stream_in_chunks_equals_whole_run(tables, fmt, rtol):
    """Bit-identical in c3x.  In float64 the sample instants t0 + k/fs of a chunk round
    differently from the whole record's (|dt| <= a few ulp of t, ~1e-15 s), so the keyphasor
    deltas -- and the features through them -- may move in the last bits: rtol 1e-9 is 10**6
    times that, and still catches any lost or doubled sample (an O(1e-3) change)."""
    rec = simulate("rotor-kit", "imbalance", seconds=5.0, seed=9, restart=1)
    cfg = TargetConfig(fmt=fmt, frontend="ideal", settle_s=1.0)
    whole = Target(cfg)
    whole.boot(tables)
    want = whole.run([rec]).windows
    got = list(run(_chunks(rec, 7), tables, config=cfg))
    assert len(want) == len(got) == (1000 - 200) // 100
    for w, g in zip(want, got):
        assert (g.window, g.decision) == (w.window, w.decision)
        np.testing.assert_allclose(g.features, w.features, rtol=rtol, atol=0)
        np.testing.assert_allclose(g.scores, w.scores, rtol=rtol, atol=rtol)
        assert g.t == pytest.approx(w.t, abs=1e-9)


def test_stream_keeps_no_records_and_reports_the_run(tables):
    rec = simulate("rotor-kit", "normal", seconds=3.0, seed=9)
    target = Target(TargetConfig(fmt="float64", settle_s=1.0))
    target.boot(tables)
    n = sum(1 for _ in target.stream(_chunks(rec, 3)))
    trace = target.last_trace
    assert n == 4 and trace.windows == [] and trace.samples == rec.n
    assert 0 < trace.isr.mean < trace.isr.budget


def test_run_with_a_bad_image_says_why_before_any_sample():
    with pytest.raises(Exception, match="magic|truncated|short"):
        list(run(iter(()), b"not tables", config=TargetConfig()))
