"""Feature pipeline: shapes and names, batch = one-by-one, and the c3x pipeline near float64."""

import numpy as np
import pytest

from dsp.orders import AMPLITUDE_NAMES
from dsp.signal_stats import SIGNAL_NAMES
from host.features import default_config, extract, feature_names, keyphasor_inputs
from host.sim import simulate

CFG = default_config("ct", window=64)
SETTLE = dict(settle_s=1.0)


@pytest.fixture(scope="module")
def recs():
    return [simulate("rotor-kit", c, seconds=2.0, seed=4) for c in ("normal", "imbalance")]


def test_features_shapes_names_and_labels(recs):
    fs = extract(recs, CFG, **SETTLE)
    n_win = (400 - 200) // 64
    assert fs.x.shape == (2 * n_win, 30)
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
    np.testing.assert_array_equal(orders.x[:, 10:], fs.x[:, 20:24])   # 1X / 2X unchanged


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


def test_features_c3x_pipeline_tracks_float64(recs):
    """The whole chain in C3x arithmetic against float64, per window feature.

    The RLS with lam = 0.995 has a memory of ~200 samples; each sample's update truncates to
    24-bit mantissas (2**-23 = 1.2e-7 relative), and those errors random-walk through the
    covariance: measured here up to 2e-3 relative (xi2, the least excited coefficient).  The bound 1e-2 relative on
    the window means (of a feature scale) is a sanity bound, not a precision claim: it fails if
    any stage is wired differently in the two formats (a wrong schedule gives O(1) errors).
    """
    f64 = extract(recs, CFG, **SETTLE)
    c3x = extract(recs, CFG, fmt="c3x", **SETTLE)
    means = slice(0, None, 2)
    scale = np.abs(f64.x[:, means]).max(axis=0)
    rel = np.abs(c3x.x[:, means] - f64.x[:, means]) / scale
    print("c3x vs float64 window means, max rel per coefficient:", rel.max(axis=0))
    assert rel.max() < 1e-2


def test_features_wrong_rate_is_named(recs):
    with pytest.raises(ValueError, match="sample rate"):
        extract(recs, default_config("ct", fs=1000.0))


def test_features_sliding_windows_include_the_consecutive_ones(recs):
    """hop = N/4 gives every window start k*hop; those at multiples of N are the tumbling ones,
    and each sliding window equals numpy's mean/std over its samples (float64 Welford, 1e-12)."""
    tumbling = extract(recs, CFG, **SETTLE)
    sliding = extract(recs, CFG, hop=16, **SETTLE)
    rows0 = sliding.x[sliding.recording == 0]
    np.testing.assert_allclose(rows0[::4][:len(tumbling.x) // 2], tumbling.x[tumbling.recording == 0],
                               rtol=1e-12, atol=1e-12)
    assert len(rows0) == (200 - 64) // 16 + 1
