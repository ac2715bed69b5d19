"""Numerical faults forced one by one: detected, counted, reported, recovered from.

Kernel level (dsp, fast): an RLS denominator <= 0 (P not positive definite) resets P to p0 I and
keeps theta; covariance wind-up past ``trace_max`` (lam < 1, collinear regressors) resets P;
fixed point saturates and counts every overflow; the C3x saturates on overflow and flushes on
underflow, counting both; the UD form of the RLS cannot lose positive definiteness at all.
Firmware level (``rotorfdi run --json``): the same faults, provoked by tables settings and
number formats, appear in the run summary's ``events`` while every window still yields finite
features and a decision.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.rls import p_matrix, rls_init, rls_step, ud_factors
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.tables import FeatureSelection, InputScaling
from host import cli
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import write_recording
from host.sim import simulate

FORMATS = ("float64", "ieee32", "c3x", "q16.16")


def _words(ar, values):
    return [ar.encode(float(v)) for v in values]


@pytest.mark.parametrize("fmt", FORMATS)
def test_non_positive_denominator_resets_p_and_keeps_theta(fmt):
    ar = make_arith(fmt)
    state = rls_init(2, p0=10.0, ar=ar, theta0=[0.5, -0.25])
    state.p = _words(ar, [-4.0, 0.0, -4.0])          # P = -4 I: not positive definite
    theta = [ar.decode(w) for w in state.theta]
    state, _ = rls_step(state, _words(ar, [1.0, 1.0]), ar.encode(3.0), lam=1.0, ar=ar)
    assert int(state.bad_denominators) == 1 and int(state.resets) == 0 and state.diverged
    assert [ar.decode(w) for w in state.theta] == theta
    assert np.array_equal(p_matrix(state, ar=ar), 10.0 * np.eye(2))


def _windup(fmt, steps, trace_max=None):
    """lam 0.5, collinear regressors psi = (1, 1): P doubles per step along (1, -1)."""
    ar = make_arith(fmt)
    state, psi, traces = rls_init(2, p0=1.0, ar=ar), _words(ar, [1.0, 1.0]), []
    for _ in range(steps):
        state, _ = rls_step(state, psi, ar.encode(1.0), lam=0.5, ar=ar, trace_max=trace_max)
        traces.append(float(np.trace(p_matrix(state, ar=ar))))
    return state, np.array(traces)


@pytest.mark.parametrize("fmt", ("float64", "c3x"))
def test_covariance_windup_is_bounded_by_trace_resets(fmt):
    state, traces = _windup(fmt, 40, trace_max=100.0)
    assert int(state.resets) >= 4 and int(state.bad_denominators) == 0
    assert traces.max() <= 100.0 and traces.min() > 0


def test_windup_without_a_bound():
    """float64 winds up without limit; c3x loses positive definiteness, resets, starts again."""
    state, traces = _windup("float64", 60)
    assert traces[-1] > 1e16 and int(state.bad_denominators) == 0
    state, traces = _windup("c3x", 60)
    first = int(np.argmax(traces[1:] < traces[:-1])) + 1      # the first drop: a reset
    assert int(state.bad_denominators) >= 1 and int(state.resets) == 0
    assert traces[first - 1] > 1e6 and traces[first] == 2.0   # P = p0 I again
    assert traces.max() < 1e8


def test_fixed_point_saturates_and_counts_overflow():
    ar = make_arith("q8.24")
    top = 128.0 - 2.0 ** -24
    big = ar.load(ar.encode(np.array([100.0, -100.0, 1.0])))
    assert ar.decode(ar.store(ar.add(big, big))).tolist() == [top, -128.0, 2.0]
    assert ar.events["overflow"] == 2
    assert ar.decode(ar.encode(1e6)) == top and ar.events["overflow"] == 3
    twenty = ar.load(ar.encode(20.0))
    assert ar.decode(ar.store(ar.mul(twenty, twenty))) == top and ar.events["overflow"] == 4


def test_c3x_saturates_on_overflow_and_flushes_on_underflow():
    ar = make_arith("c3x")
    huge, tiny = ar.load(ar.encode(1e30)), ar.load(ar.encode(1e-30))
    product = ar.decode(ar.store(ar.mul(huge, huge)))
    assert 3.4e38 < product < 3.41e38 and ar.events["overflow"] == 1
    assert ar.decode(ar.store(ar.mul(ar.neg(huge), huge))) < -3.4e38
    assert ar.events["overflow"] == 2
    assert ar.decode(ar.store(ar.mul(tiny, tiny))) == 0.0 and ar.events["underflow"] == 1


# ---- through the firmware and the CLI's run summary -------------------------------------------

def _image(path, **settings):
    cfg = replace(default_config("ct", window=32, alarm_latch=2), **settings)
    rng = np.random.default_rng(1)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=rng.normal(size=(2, 2, 3)),
                        term_mask=np.ones((2, 2, 2), dtype=bool), labels=("normal", "imbalance"))
    sel = FeatureSelection((0, 8), tuple(feature_names("ct")[i] for i in (0, 8)))
    path.write_bytes(export_tables(net, config=cfg, selection=sel, number_format="c3x",
                                   scaling=InputScaling(np.array([150.0, 0.2]),
                                                        np.array([0.1, 10.0]))))
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "imbalance.csv"
    return write_recording(simulate("rotor-kit", "imbalance", seconds=0.75, seed=2), path)


@pytest.mark.parametrize("settings, fmt, want, absent", [
    (dict(lam=0.5, trace_max=1e4), "c3x", ("rls_covariance_resets",), ()),
    (dict(p0=1e30, rls_form="conventional"), "c3x", ("overflow", "underflow",
                                                      "rls_bad_denominators"), ()),
    (dict(rls_form="conventional"), "q8.24", ("overflow", "rls_bad_denominators"), ()),
    # UD: no bad denominator is possible, and with D_j (alpha_j / alpha_j+1) no product
    # exceeds D_j (dsp.rls): p0 = 1e30 stays 8 decades below the c3x range
    (dict(p0=1e30), "c3x", (), ("overflow",)),
    ({}, "q8.24", ("overflow",), ()),
], ids=["windup-c3x", "p0-1e30-c3x", "q8.24", "p0-1e30-c3x-ud", "q8.24-ud"])
def test_faults_are_counted_in_the_run_summary(recording, tmp_path, capsys, settings, fmt, want,
                                               absent):
    tables = _image(tmp_path / "tables.bin", **settings)
    code = cli.main(["run", "--tables", str(tables), str(recording), "--format", fmt,
                     "--settle", "0.25", "--json", "--out", str(tmp_path / "log.jsonl")])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["format"] == fmt
    for event in want:
        assert summary["events"].get(event, 0) > 0, (event, summary["events"])
    for event in absent:
        assert summary["events"].get(event, 0) == 0, (event, summary["events"])
    if settings.get("rls_form", default_config("ct").rls_form) == "ud":
        assert summary["events"].get("rls_bad_denominators", 0) == 0
    log = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert summary["windows"] == len(log) == 3
    assert all(np.all(np.isfinite(r["features"] + r["scores"])) and r["class"] for r in log)


def test_healthy_tables_raise_none_of_these(recording, tmp_path, capsys):
    tables = _image(tmp_path / "tables.bin")
    assert cli.main(["run", "--tables", str(tables), str(recording), "--format", "c3x",
                     "--settle", "0.25", "--json"]) == 0
    events = json.loads(capsys.readouterr().out)["events"]
    for event in ("overflow", "rls_covariance_resets", "rls_bad_denominators"):
        assert events.get(event, 0) == 0, events


def _windup_ud(fmt, steps):
    ar = make_arith(fmt)
    state, psi = rls_init(2, p0=1.0, ar=ar, form="ud"), _words(ar, [1.0, 1.0])
    traces, d_min = [], []
    for _ in range(steps):
        state, _ = rls_step(state, psi, ar.encode(1.0), lam=0.5, ar=ar)
        traces.append(float(np.trace(p_matrix(state, ar=ar))))
        d_min.append(float(ud_factors(state, ar=ar)[1].min()))
    return state, np.array(traces), np.array(d_min)


@pytest.mark.parametrize("fmt, u", [("c3x", 2.0 ** -23), ("ieee32", 2.0 ** -24)])
def test_ud_form_stays_positive_definite_where_the_conventional_one_does_not(fmt, u):
    """The collinear wind-up above (c3x conventional: bad denominators) in Bierman's UD form:
    D >= 0 by construction (every D_j' is a product and quotient of positives), so no bad
    denominator and no reset; while P is within single precision's range of conditioning
    (trace < 1/u), trace(P) follows float64's: relative error <= k (4d + 10) u after k steps
    (each step perturbs each factor by c_ud u relative, and D's errors add as D multiplies)."""
    if fmt == "c3x":
        assert int(_windup(fmt, 60)[0].bad_denominators) >= 1   # test_windup_without_a_bound
    state, traces, d_min = _windup_ud(fmt, 60)
    assert int(state.bad_denominators) == 0 and int(state.resets) == 0
    assert d_min.min() > 0
    _, want, _ = _windup_ud("float64", 60)
    k = np.arange(1, 61)
    ok = want < 1 / u
    rel = np.abs(traces - want) / want
    assert np.all(rel[ok] <= k[ok] * (4 * 2 + 10) * u)
    assert np.all(np.diff(traces) > 0)                # winds up, never drops (no reset)


def _collinear_sinusoids(k=3000, seed=0):
    """The DT regressors at constant speed: f(k), f(k-1) of a 1X sinusoid (4 regressors in a
    2-d span; phase jitter 1e-4 rad per sample as the keyphasor leaves it), lam 0.995."""
    rng = np.random.default_rng(seed)
    w = 2 * np.pi * 25 / 200
    phi = w * np.arange(k) + 1e-4 * np.cumsum(rng.standard_normal(k))
    psi = np.stack([np.cos(phi), np.cos(phi - w), np.sin(phi), np.sin(phi - w)], 1)
    return psi, psi @ np.array([0.3, -0.2, 0.1, 0.4]) + 1e-3 * rng.standard_normal(k)


@pytest.mark.parametrize("fmt", ["c3x", "ieee32"])
def test_ud_form_tracks_float64_on_collinear_sinusoids(fmt):
    """Conventional single precision loses positive definiteness here (bad denominators, P
    reset); UD does not, and its prediction psi^T theta -- the identified part; theta along the
    unexcited directions is not identified and differs by format -- stays within 1e-3 of the
    signal of float64's (measured 1.2e-4 c3x, 1.4e-4 ieee32: empirical, the leakage of rounding
    from the wound-up directions; the conventional c3x form is at 1.1e-2)."""
    from dsp.rls import rls_run
    psi, y = _collinear_sinusoids()
    _, want = rls_run(psi, y, lam=0.995, p0=1e3, ar=make_arith("float64"))
    conv, _ = rls_run(psi, y, lam=0.995, p0=1e3, ar=make_arith(fmt))
    assert int(conv.bad_denominators) >= 1
    ar = make_arith(fmt)
    ud, got = rls_run(psi, y, lam=0.995, p0=1e3, ar=ar, form="ud")
    assert int(ud.bad_denominators) == 0 and int(ud.resets) == 0
    assert ud_factors(ud, ar=ar)[1].min() > 0
    last = slice(-200, None)
    err = np.abs(np.einsum("kd,kd->k", psi[last], got[last] - want[last])).max()
    assert err <= 1e-3 * np.abs(y[last]).max()
    eig = np.linalg.eigvalsh(p_matrix(ud, ar=ar))
    assert eig.min() > 0 and eig.max() > 1e9          # wound up, as float64's, not reset
