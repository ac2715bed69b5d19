"""The c3x firmware decides as the float64 firmware on the paper protocol (issue 6, issue 16).

For each rig and model case: train on the protocol's training records (restart 0) and replay
(hardware front end: 12-bit ADC codes and the timer-1 pulse latch) the five recall restarts (10
sets per record: 300 sets on the kit's six conditions, 250 on the fan's five) through the
firmware model three times:

  float64 leg     float64-exported tables, float64 firmware (the reference);
  c3x leg         c3x-exported tables, c3x firmware;
  c3x tables      c3x-exported tables replayed in float64 (table rounding alone).

Per-window noise.  A first-order running error bound (Higham, Accuracy and Stability of
Numerical Algorithms, ch. 3) on |score - float64 score| of each output of each window, about
the float64 leg's intermediates, computed in numpy from an independent textbook SONFIN.  Units:
t for a table word (c3x 2**-23: the stored width, 1/w of the stored width and every other
value are rounded once or twice, 2t for 1/w), u for an operation and e_m = 2u for MPYF (c3x
truncates both operands to 24-bit mantissas), exp (21 + |a|) u, recip 5u, asinh
(75 + 2 |asinh a|) u absolute (docs/arithmetic.md).  e_j is the measured difference of the two
legs' selected raw features x_j (the c3x leg's feature kernels ran in c3x), o, s the scaling:

    scaling  |dz_j|  <= s (e_j + t |o| + u (|x_j| + |o|)) + (t + e_m) |z_j|,  z = (x - o) s
             |dx_s|  <= |dz| / sqrt(1 + z**2) + u (75 + 2 |x_s|) + u |x_s|   x_s = asinh z
    layer 2  |dd_k|  <= iw_k (|dx_s| + t |c_k| + u (|x_s| + |c_k|)) + (2t + e_m) |d_k|
             |dq_k|  <= 2 |d_k| dd_k + dd_k**2 + (e_m + u) q_k     (the square's exact change)
    layer 3  |dD_i|  <= sum_j |dq| + (n + 2) u s_i     (D_i = s_i - s_min; an error in s_min
             scales every F'_i alike and the normalization cancels it; the cap is 1-Lipschitz)
    exp      rF_i     = |dD_i| + (21 + D_i) u + u      relative error of the stored F'_i
    sum      rT       = sum_i phi_i rF_i + R u
    layer 5  |df_oi| <= (t + (n + 3) u + e_m) (|a0| + sum_j |a_j x_s,j|) + sum_j |a_j| |dx_s,j|
    layer 6  |dy_o|  <= sum_i phi_i (|f_oi| (rF_i + e_m + R u) + |df_oi|)
                        + |y_o| (rT + 5u + e_m + u)

The numerator/sum cancellation is neglected (so the bound is safe); the O(u**2) terms are
covered by an additive 1e-12 (1 + |y|).  The c3x leg takes t = u = 2**-23; the float64 leg
itself t = 0 (float64 tables are the trained values), u = 2**-52, and its asinh carries the
float64 ln's error against np.log, measured (0 since float64's ln is numpy's; 7.05e-11 when it
ran the project's polynomial); the c3x-tables-in-float64 leg t = 2**-23, u = 2**-52, the same
ln error and e_j = 0 (the same float64 front end).  A window's noise on |leg - float64|
is the leg's bound plus the float64 leg's.  Measured worst |difference| / noise: float64 leg
against the textbook 0.14-0.60, c3x 0.47-0.68, c3x tables in float64 0.08-0.11 (measured
2026-12-17 at commit c619826), so the bound is tight to a factor of about 2 where it matters.

Asserted on every run: the c3x leg's SONFIN inputs and scores differ from float64 (0 < noise:
the format argument reaches the kernels); every window's score difference lies within its
noise; a decision differs only where the float64 margin (best score minus the score of the
class the other leg chose) is at most the two classes' noise together -- a flip outside that is
a wiring or format bug, not rounding; identical decisions on >= 99.9 % of all windows.  The
same for the c3x-rounded tables replayed in float64, whose decision differences are printed
apart.
"""

import functools
from dataclasses import dataclass

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.sonfin import S_CAP
from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S
from host.paper import paper_config, protocol_recordings
from host.train import export, train

RUNS = [("rotor-kit", "ct"), ("rotor-kit", "dt"), ("fan", "ct"), ("fan", "dt")]
C3X_U, F64_U = 2.0**-23, 2.0**-52


@dataclass(frozen=True)
class Leg:
    """One replay, windows in (stream, window) order: decisions, scores, selected raw inputs."""

    keys: list
    decision: np.ndarray
    scores: np.ndarray
    inputs: np.ndarray


def _replay(tables, recs, fmt, selection) -> Leg:
    target = Target(TargetConfig(fmt=fmt, settle_s=SETTLE_S))          # ADC, timer latch
    target.boot(tables)
    windows = sorted(target.run(recs).windows, key=lambda w: (w.stream, w.window))
    return Leg([(w.stream, w.window) for w in windows],
               np.array([w.decision for w in windows]),
               np.array([w.scores for w in windows], dtype=np.float64),
               np.array([w.features for w in windows], dtype=np.float64)[:, list(selection)])


@pytest.fixture(scope="module")
def runs():
    out = {}
    for rig, model in RUNS:
        training, recall = protocol_recordings(rig, seed=1, restarts=5)
        trained = train(training, paper_config(model), seed=1)
        f64 = load_tables(export(trained, "float64"))
        c3x = load_tables(export(trained, "c3x"))
        sel = f64.selection.indices
        assert c3x.number_format == "c3x" and f64.number_format == "float64"
        out[(rig, model)] = dict(tables=f64, sets=10 * len(recall),
                                 f64=_replay(f64, recall, "float64", sel),
                                 c3x=_replay(c3x, recall, "c3x", sel),
                                 c3x_tables=_replay(c3x, recall, "float64", sel))
    return out


def _textbook(net, scaling, x):
    """The six layers of docs/sonfin.md §1 in numpy on raw inputs x (W, n), and intermediates."""
    assert net.lt is None                          # the bound below is written for R = I
    z = (x - scaling.offset) * scaling.scale
    xs = np.arcsinh(z) if scaling.asinh else z
    d = (xs[:, net.mf_input] - net.mf_centre) / net.mf_width
    s = (d * d)[:, net.rule_mf].sum(axis=2)
    big_d = np.minimum(s - s.min(axis=1, keepdims=True), S_CAP)
    f_rel = np.exp(-big_d)
    phi = f_rel / f_rel.sum(axis=1, keepdims=True)
    f = net.consequent[None, :, :, 0] + np.einsum("orj,wj->wor", net.consequent[:, :, 1:], xs)
    y = np.einsum("wr,wor->wo", phi, f)
    return y, dict(z=z, xs=xs, d=d, s=s, D=big_d, phi=phi, f=f)


def _noise(net, scaling, x, e_in, *, t, u, eps_asinh=0.0):
    """Per-window, per-output bound on |score - textbook score| (module docstring) of a leg
    whose raw inputs differ from x (W, n) by e_in (W, n); (textbook y, bound)."""
    em, n, r = 2 * u, net.n_inputs, net.n_rules
    y, m = _textbook(net, scaling, x)
    z, xs, d, s, big_d, phi, f = (m[k] for k in ("z", "xs", "d", "s", "D", "phi", "f"))
    o, sc = np.abs(scaling.offset), np.abs(scaling.scale)
    dz = sc * (e_in + t * o + u * (np.abs(x) + o)) + (t + em) * np.abs(z)
    if scaling.asinh:
        dxs = dz / np.sqrt(1 + z * z) + eps_asinh + u * (75 + 2 * np.abs(xs)) + u * np.abs(xs)
    else:
        dxs = dz + u * np.abs(z)
    c, iw = net.mf_centre, 1.0 / net.mf_width
    xk = xs[:, net.mf_input]
    dd = iw * (dxs[:, net.mf_input] + t * np.abs(c) + u * (np.abs(xk) + np.abs(c))) \
        + (2 * t + em) * np.abs(d)
    dq = 2 * np.abs(d) * dd + dd * dd + (em + u) * d * d     # (d + dd)^2 - d^2, exactly
    dbig_d = dq[:, net.rule_mf].sum(axis=2) + (n + 2) * u * s
    r_f = dbig_d + (21 + big_d) * u + u
    r_t = (phi * r_f).sum(axis=1) + r * u
    a = np.abs(net.consequent)
    mag = a[None, :, :, 0] + np.einsum("orj,wj->wor", a[:, :, 1:], np.abs(xs))
    df = (t + (n + 3) * u + em) * mag + np.einsum("orj,wj->wor", a[:, :, 1:], dxs)
    dy = np.einsum("wr,wor->wo", phi, np.abs(f) * (r_f + em + r * u)[:, None, :] + df)
    dy += np.abs(y) * (r_t + 5 * u + em + u)[:, None]
    return y, dy + 1e-12 * (1 + np.abs(y))


def _judge(ref: Leg, other: Leg, bound) -> tuple[list, float]:
    """Windows whose decisions differ, each (key, float64 margin, allowed margin); and the
    largest score difference over bound."""
    assert ref.keys == other.keys
    flips = []
    for w in np.flatnonzero(ref.decision != other.decision):
        best, chosen = ref.decision[w], other.decision[w]
        if min(best, chosen) < 0:                  # an undecided window on one side only
            flips.append((ref.keys[w], np.inf, 0.0))
            continue
        flips.append((ref.keys[w], float(ref.scores[w, best] - ref.scores[w, chosen]),
                      float(bound[w, best] + bound[w, chosen])))
    return flips, float(np.max(np.abs(other.scores - ref.scores) / bound))


@functools.cache
def _float64_log_error() -> float:
    """The float64 firmware's ln error (hence its asinh's), measured against np.log on 10**6
    mantissas in [1, 2): 0 with numpy's ln (dsp.formats.ieee_arith), the truncation error if a
    polynomial routine ran (ln a = e ln2 + ln m depends on the mantissa alone)."""
    a = np.linspace(1.0, 2.0, 10**6 + 1)
    return float(np.max(np.abs(make_arith("float64").log(a) - np.log(a))))


def _reference_noise(tables, ref: Leg):
    """The float64 leg's own bound against the textbook (exact float64 tables: t = 0)."""
    return _noise(tables.network, tables.scaling, ref.inputs, np.zeros_like(ref.inputs),
                  t=0.0, u=F64_U, eps_asinh=_float64_log_error())


def _check(runs, leg: str, *, u, eps_asinh) -> int:
    """The module docstring's assertions for one leg (c3x-rounded tables, t = 2**-23; the
    arithmetic unit u, the asinh error) against the float64 leg; how many decisions differ."""
    total, flips = 0, []
    for (rig, model), run in runs.items():
        ref, other, tables = run["f64"], run[leg], run["tables"]
        assert len(ref.keys) == run["sets"]                # 10 sets per record
        e_in = np.abs(other.inputs - ref.inputs)
        _, bound = _noise(tables.network, tables.scaling, ref.inputs, e_in, t=C3X_U, u=u,
                          eps_asinh=eps_asinh)
        bound = bound + _reference_noise(tables, ref)[1]
        ours, worst = _judge(ref, other, bound)
        diff = np.abs(other.scores - ref.scores)
        print(f"{leg} {rig} {model}: {len(ours)} decisions differ of {len(ref.keys)}; score "
              f"difference max {diff.max():.3g}, median {np.median(diff):.3g}; noise median "
              f"{np.median(bound):.3g}; worst difference / noise {worst:.3g}")
        assert np.max(diff) > 0, (leg, rig, model)          # the legs really differ
        assert worst <= 1.0, (leg, rig, model, worst)       # every window within its noise
        flips += [(rig, model, *f) for f in ours]
        total += len(ref.keys)
    for rig, model, key, margin, allowed in flips:
        print(f"{leg} {rig} {model} window {key}: float64 margin {margin:.3g}, noise {allowed:.3g}")
        assert margin <= allowed, (leg, rig, model, key, margin, allowed)
    assert len(flips) <= 0.001 * total, flips
    return len(flips)


def test_float64_leg_is_the_textbook_network_on_float64_tables(runs):
    """The reference: float64 firmware scores equal the numpy SONFIN on its own inputs within
    the float64 bound (exact tables: t = 0) -- the float64 export is not rounded."""
    for (rig, model), run in runs.items():
        y, bound = _reference_noise(run["tables"], run["f64"])
        err = np.abs(run["f64"].scores - y)
        print(f"float64 {rig} {model}: largest |score - textbook| {err.max():.3g}, "
              f"worst / bound {np.max(err / bound):.3g}")
        assert np.all(err <= bound), (rig, model)


def test_c3x_decisions_equal_float64_on_the_paper_protocol(runs):
    for (rig, model), run in runs.items():
        assert np.max(np.abs(run["c3x"].inputs - run["f64"].inputs)) > 0, (rig, model)
    _check(runs, "c3x", u=C3X_U, eps_asinh=0.0)


def test_c3x_rounded_tables_replayed_in_float64(runs):
    """The issue-6 shortcut, reported apart: c3x-rounded tables in the float64 firmware differ
    from the float64-table run by the table rounding alone, within its bound."""
    for (rig, model), run in runs.items():
        assert np.array_equal(run["c3x_tables"].inputs, run["f64"].inputs), (rig, model)
    flips = _check(runs, "c3x_tables", u=F64_U, eps_asinh=_float64_log_error())
    print(f"c3x-rounded tables in float64: {flips} decisions differ from the float64 tables")
