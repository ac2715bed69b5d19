"""Feature pipeline: shapes and names, batch = one-by-one, the c3x pipeline near float64, and
the training features equal to the window features ``rotorfdi run`` logs, bit for bit."""

import json

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.orders import AMPLITUDE_NAMES
from dsp.signal_stats import SIGNAL_NAMES
from firmware_model.tables import FeatureSelection, InputScaling, n_window_lanes
from firmware_model.target import TargetConfig
from host import cli
from host.exporter import export_tables
from host.features import coefficients, default_config, extract, feature_names, keyphasor_inputs
from host.recording import write_recording
from host.sim import simulate

from small_network import small_net

CFG = default_config("ct", window=64)
SETTLE = dict(settle_s=1.0)


@pytest.fixture(scope="module")
def recs():
    return [simulate("rotor-kit", c, seconds=2.0, seed=4) for c in ("normal", "imbalance")]


def test_features_shapes_names_and_labels(recs):
    fs = extract(recs, CFG, **SETTLE)
    n_win = (400 - 200) // 64
    assert fs.x.shape == (2 * n_win, 34)
    assert fs.names == feature_names("ct", orders=True, signal=True)
    assert fs.names[10:18] == ("mean(y1)", "std(y1)", "mean(y2)", "std(y2)", "mean(eps1)",
                               "std(eps1)", "mean(eps2)", "std(eps2)")
    assert fs.names[18:20] == ("amp(y1,0.5X)", "amp(y2,0.5X)")
    assert fs.names[20:24] == AMPLITUDE_NAMES and fs.names[26:] == SIGNAL_NAMES
    assert list(fs.labels) == ["normal"] * n_win + ["imbalance"] * n_win
    assert np.all(np.isfinite(fs.x))
    paper = extract(recs, default_config("ct", window=64, orders=False), **SETTLE)
    np.testing.assert_array_equal(paper.x, fs.x[:, :10])        # the paper's ten, unchanged
    orders = extract(recs, default_config("ct", window=64, signal=False), **SETTLE)
    assert orders.names == feature_names("ct", orders=True)
    # 1X / 2X: the same joint least-squares fit without ½X and 3X in the basis -- over a
    # window of non-whole turns the orders are not orthogonal, so leaving two out moves the
    # others by what those leak (here < 0.01 um, 1 % of a 1 um amplitude)
    np.testing.assert_allclose(orders.x[:, 10:], fs.x[:, 20:24], rtol=0, atol=0.01)


def test_order_amplitudes_see_the_imbalance(recs):
    """The imbalance rig's extra unbalance raises the 1X response of both probes (the order
    features' reason to be: dsp/orders.py)."""
    fs = extract(recs, CFG, **SETTLE)
    one_x = [fs.names.index(n) for n in ("amp(y1,1X)", "amp(y2,1X)")]
    normal, imbalance = (fs.x[fs.labels == c][:, one_x].mean(axis=0)
                         for c in ("normal", "imbalance"))
    assert np.all(imbalance > 1.2 * normal), (normal, imbalance)


def test_features_batch_equals_one_recording_at_a_time(recs):
    both = extract(recs, CFG, **SETTLE)
    one = extract(recs[1:], CFG, **SETTLE)
    np.testing.assert_array_equal(both.x[both.recording == 1], one.x)


def test_features_keyphasor_inputs_one_pulse_per_revolution(recs):
    pulse, delta = keyphasor_inputs(recs[0])
    assert abs(pulse.sum() - 25 * 2.0) <= 1                 # 1500 rpm for 2 s
    assert np.all((delta >= 0) & (delta < 1 / 200.0))


# c3x - float64 per window-mean column, max over the windows of both recordings, relative to the
# column's float64 scale: measured 2026-12-17 (the line test_features_c3x_pipeline_tracks_float64
# prints with -s); the regression bound is 10x each.  The order amplitudes and nonsync
# re-measured 2026-12-19 for the joint least-squares fit of the orders (dsp.orders): nonsync
# is the fit's residual power var(y') - ||z||^2, a difference of powers ~var(y) / nonsync^2
# ~ 10^3 times larger than it, so single-precision rounding of the window means and of the
# Cholesky factor shows there 30x more than before (1.2e-4 -> 3.7e-3 of the column's scale).
C3X_MEASURED = {
    "mean(omega01)": 2.466e-07, "mean(omega02)": 3.029e-07, "mean(xi1)": 3.200e-06,
    "mean(xi2)": 9.095e-07, "mean(e)": 1.792e-06, "mean(y1)": 2.994e-05, "mean(y2)": 1.491e-05,
    "mean(eps1)": 2.084e-04, "mean(eps2)": 1.084e-04, "amp(y1,0.5X)": 1.762e-04,
    "amp(y1,1X)": 1.194e-07, "amp(y1,2X)": 8.065e-06, "amp(y1,3X)": 2.612e-05,
    "nonsync(y1)": 3.688e-03, "crest(eps1)": 1.652e-05,
    "band_rms(y1)": 1.584e-07, "kurt(y1)": 6.881e-07,         # measured 2027-01 (bearing lane)
}


def test_features_c3x_pipeline_tracks_float64(recs):
    """The whole chain in C3x arithmetic against float64, per window feature (every second
    column: the means, and every second window-end feature).

    The RLS with lam = 0.995 has a memory of ~200 samples; each sample's update rounds to
    24-bit mantissas (2**-23 = 1.2e-7 relative), and those errors random-walk through the
    covariance.  Two bounds: 1e-2 relative to the column's scale is a sanity bound, not a
    precision claim (a stage wired differently in the two formats gives O(1) errors); the
    regression bound is 10x the error measured per column (C3X_MEASURED, up to 2.1e-4 on
    mean(eps1): the residual, a small difference of large terms, against its own small scale).
    """
    f64 = extract(recs, CFG, **SETTLE)
    c3x = extract(recs, CFG, fmt="c3x", **SETTLE)
    means = slice(0, None, 2)
    scale = np.abs(f64.x[:, means]).max(axis=0)
    rel = (np.abs(c3x.x[:, means] - f64.x[:, means]) / scale).max(axis=0)
    names = f64.names[means]
    print("c3x vs float64 window means, max rel per column:",
          ", ".join(f"{n} {r:.3e}" for n, r in zip(names, rel)))
    assert rel.max() < 1e-2
    assert list(names) == list(C3X_MEASURED)
    over = {n: f"{r:.3e} > {10 * C3X_MEASURED[n]:.3e}" for n, r in zip(names, rel)
            if r > 10 * C3X_MEASURED[n]}
    assert not over, f"above the regression bound (10x measured): {over}"


def test_features_wrong_rate_is_named(recs):
    with pytest.raises(ValueError, match="sample rate"):
        extract(recs, default_config("ct", fs=1000.0))


def test_features_sliding_windows_include_the_consecutive_ones(recs):
    """hop = N/4 gives every window start k*hop; those at multiples of N are the tumbling ones
    (the same stream through the same operations: bit-identical), and each sliding window's
    mean/std equal numpy's over its samples of the per-sample lanes the pipeline windows
    (host.features.coefficients, float64, from exact micrometres: the ideal front end).

    Tolerance: float64 Welford (u = 2**-53), the forms of tests/test_kernel_accuracy.py's window
    bound: mean within (N + 1)/2 * 3u max|x|, std within 4 N u (1 + |mean|/std) relative; plus
    numpy's pairwise sums, (log2 N + 1) u max|x| for the mean and (log2 N + 3) u relative for
    the std.  Measured 2026-12-17: at most 0.062 of that bound (mean) and 0.018 (std).
    """
    ideal = dict(card=TargetConfig(frontend="ideal"), **SETTLE)   # exact um: no ADC steps
    tumbling = extract(recs, CFG, **ideal)
    sliding = extract(recs, CFG, hop=16, **ideal)
    rows0 = sliding.x[sliding.recording == 0]
    np.testing.assert_array_equal(rows0[::4][:len(tumbling.x) // 2],
                                  tumbling.x[tumbling.recording == 0])
    n, hop, lanes = CFG.window, 16, n_window_lanes(CFG)
    settle = int(round(SETTLE["settle_s"] * CFG.fs))
    x = coefficients(recs, CFG, make_arith("float64"))[settle:, :, :lanes]      # (K, B, L)
    starts = np.arange(0, len(x) - n + 1, hop)
    assert len(rows0) == len(starts) == (200 - 64) // 16 + 1
    win = np.stack([x[s:s + n] for s in starts])                             # (W, N, B, L)
    mean, std = win.mean(axis=1), win.std(axis=1, ddof=1)                    # (W, B, L)
    assert np.all(std > 0)
    u = 2.0 ** -53
    tol_m = ((n + 1) / 2 * 3 + np.log2(n) + 1) * u * np.abs(win).max(axis=1)
    tol_s = (4 * n * (1 + np.abs(mean) / std) + np.log2(n) + 3) * u * std
    for b in (0, 1):
        got = sliding.x[sliding.recording == b][:, :2 * lanes]
        err_m, err_s = np.abs(got[:, 0::2] - mean[:, b]), np.abs(got[:, 1::2] - std[:, b])
        ratio_m, ratio_s = np.max(err_m / tol_m[:, b]), np.max(err_s / tol_s[:, b])
        print(f"recording {b}: error / Welford bound: mean {ratio_m:.3f}, std {ratio_s:.3f}")
        assert ratio_m <= 1 and ratio_s <= 1, f"recording {b}: {ratio_m:.3g}, {ratio_s:.3g}"


@pytest.fixture(scope="module")
def logged(tmp_path_factory, recs):
    """A tables image of CFG's pipeline and the imbalance recording as a file."""
    d = tmp_path_factory.mktemp("logged")
    idx = (0, 2, 4)
    sel = FeatureSelection(idx, tuple(feature_names("ct", orders=True, signal=True)[i]
                                      for i in idx))
    image = export_tables(small_net(3, 2, terms=4, seed=1), config=CFG, selection=sel,
                          scaling=InputScaling(np.zeros(3), np.ones(3)), number_format="c3x")
    (d / "t.rfdi").write_bytes(image)
    return d / "t.rfdi", write_recording(recs[1], d / "imbalance.csv")


def _run_log(tables, rec, log, *options) -> np.ndarray:
    """The window features of ``rotorfdi run --out LOG`` (the diagnosis log's lines)."""
    assert cli.main(["run", "--tables", str(tables), str(rec), "--out", str(log),
                     "--json", *options]) == 0
    return np.array([json.loads(line)["features"] for line in log.read_text().splitlines()])


@pytest.mark.parametrize("fmt", ["float64", "ieee32", "c3x"])
def test_training_features_are_the_windows_run_logs_bit_for_bit(fmt, recs, logged, tmp_path,
                                                                capsys):
    """extract -- what training and the host recall see -- equals, bit for bit, the window
    features ``rotorfdi run`` logs for the same recording (acquisition, ADC, keyphasor latch,
    chain, lanes, window ends); a sliding window at offset o is the run with ``--settle``
    moved by o samples.  Planted: extract through the ideal front end (no ADC, exact pulse
    times) differs from the run, so the comparison sees the acquisition path."""
    tables, rec = logged
    consecutive = extract(recs[1:], CFG, fmt=fmt, **SETTLE).x
    np.testing.assert_array_equal(consecutive, _run_log(tables, rec, tmp_path / "a.jsonl",
                                                        "--format", fmt, "--settle", "1.0"))
    o, hop = 32, 16
    sliding = extract(recs[1:], CFG, fmt=fmt, hop=hop, **SETTLE).x
    shifted = _run_log(tables, rec, tmp_path / "b.jsonl", "--format", fmt,
                       "--settle", repr(1.0 + o / CFG.fs))
    np.testing.assert_array_equal(sliding[o // hop::CFG.window // hop][:len(shifted)], shifted)
    ideal = extract(recs[1:], CFG, fmt=fmt, card=TargetConfig(frontend="ideal"), **SETTLE).x
    assert not np.array_equal(ideal, consecutive)
    capsys.readouterr()
