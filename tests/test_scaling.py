"""host.scaling: documented ranges, the target's (x - offset) * scale form, bad features named."""

import numpy as np
import pytest

from host.scaling import fit_scaling


def _data():
    rng = np.random.default_rng(0)
    return np.column_stack([rng.normal(220.0, 3.0, 200), rng.normal(0.02, 0.004, 200),
                            rng.uniform(1e-4, 3e-4, 200)])


def test_scaling_zscore_gives_zero_mean_unit_std_on_training_set():
    X = _data()
    s = fit_scaling(X, ["w01", "xi1", "e"])
    Z = s.apply(X)
    np.testing.assert_allclose(Z.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(Z.std(axis=0), 1.0, rtol=1e-12)
    np.testing.assert_array_equal(Z, (X - s.offset) * s.scale)


def test_scaling_minmax_maps_training_range_to_plus_minus_one():
    X = _data()
    Z = fit_scaling(X, ["a", "b", "c"], method="minmax").apply(X)
    np.testing.assert_allclose(Z.min(axis=0), -1.0, atol=1e-12)
    np.testing.assert_allclose(Z.max(axis=0), 1.0, atol=1e-12)


@pytest.mark.parametrize("col, value, match", [(1, 5.0, "feature 'b': constant"),
                                               (2, np.nan, "feature 'c': non-finite")])
def test_scaling_bad_feature_is_named(col, value, match):
    X = _data()
    X[:, col] = value
    with pytest.raises(ValueError, match=match):
        fit_scaling(X, ["a", "b", "c"])


def test_scaling_unknown_method_and_wrong_width_rejected():
    with pytest.raises(ValueError, match="unknown scaling method"):
        fit_scaling(_data(), ["a", "b", "c"], method="robust")
    with pytest.raises(ValueError, match="features"):
        fit_scaling(_data(), ["a", "b", "c"]).apply(np.zeros((2, 2)))


def test_scaling_baseline_is_asinh_of_the_distance_from_normal_in_noise_units():
    """Oracle: numpy by hand -- offset the normal rows' mean, unit the root mean of the
    conditions' variances (ddof 0), then arcsinh."""
    rng = np.random.default_rng(1)
    normal = rng.normal([1.0, 10.0], [0.1, 2.0], (100, 2))
    fault = rng.normal([4.0, 10.5], [0.3, 1.0], (50, 2))
    X, labels = np.vstack([normal, fault]), np.array(["normal"] * 100 + ["imbalance"] * 50)
    s = fit_scaling(X, ["a", "b"], method="baseline", labels=labels)
    unit = np.sqrt((normal.var(axis=0) + fault.var(axis=0)) / 2)
    np.testing.assert_allclose(s.offset, normal.mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(s.scale, 1.0 / unit, rtol=1e-14)
    assert s.asinh
    np.testing.assert_allclose(s.apply(X), np.arcsinh((X - normal.mean(axis=0)) / unit),
                               rtol=1e-13)
    # a fault three times as far from normal as the training one stays close on this scale
    far = s.apply(np.array([[1.0 + 9.0, 10.0]]))[0, 0] - s.apply(np.array([[4.0, 10.0]]))[0, 0]
    assert far < 1.2                       # ln 3 = 1.1: a log scale beyond a few noise units
    with pytest.raises(ValueError, match="'normal'"):
        fit_scaling(X, ["a", "b"], method="baseline", labels=np.array(["x"] * 150))
    with pytest.raises(ValueError, match="'normal'"):
        fit_scaling(X, ["a", "b"], method="baseline")


def test_tolerance_per_feature_family():
    """Oracle: numpy by hand, one feature of each family (host.scaling.feature_family).  A
    synchronous level (1X amplitude, the probe's spread, the band RMS, CT's e) gets
    SYNC_TOLERANCE x |its normal mean|; a probe's mean (its DC, which the gap sets)
    SYNC_TOLERANCE x the normal std of that probe; a DT forcing coefficient's mean the
    magnitude of its probe's normal 1X phasor (b1, b2 paired; b3, b4 paired); any other level
    LEVEL_TOLERANCE x |its normal mean|."""
    from host.scaling import LEVEL_TOLERANCE, SYNC_TOLERANCE, feature_family, tolerances
    rng = np.random.default_rng(2)
    names = ("mean(y1)", "std(y1)", "amp(y1,1X)", "mean(omega01)", "mean(b1_2)", "mean(b2_2)",
             "nonsync(y2)", "band_rms(y2)", "mean(b3_2)", "mean(b4_2)")
    normal = rng.normal([640.0, 9.0, 13.0, 210.0, -3.0, 4.0, 0.34, 4.1, 1.0, -2.0],
                        [0.5, 0.05, 0.06, 20.0, 0.1, 0.1, 0.01, 0.02, 0.1, 0.1], (128, 10))
    m = normal.mean(axis=0)
    assert [feature_family(n) for n in names] == [
        "position", "sync", "sync", "level", "phasor", "phasor", "level", "sync", "phasor",
        "phasor"]
    got = tolerances(normal, names, ("amp(y1,1X)", "mean(y1)", "mean(omega01)", "mean(b2_2)",
                                     "nonsync(y2)", "band_rms(y2)", "mean(b3_2)"))
    sync, level = SYNC_TOLERANCE, LEVEL_TOLERANCE
    want = [sync * abs(m[2]), sync * m[1], level * abs(m[3]),
            np.sqrt(m[4] ** 2 + m[5] ** 2), level * abs(m[6]), sync * abs(m[7]),
            np.sqrt(m[8] ** 2 + m[9] ** 2)]
    np.testing.assert_allclose(got, want, rtol=1e-14)


def test_baseline_floor_sets_the_unit_where_the_within_spread_is_smaller():
    """A new machine's normal 1X 25 % above the training run's is one unit (asinh 1 = 0.88)
    with the floor; without it, 22 within-recording noise units (asinh 22 = 3.8, where the
    training imbalance sits at asinh 182 = 5.9)."""
    rng = np.random.default_rng(3)
    normal = rng.normal([13.0, 5.0], [0.06, 2.0], (128, 2))
    fault = rng.normal([40.0, 5.0], [0.2, 2.0], (128, 2))
    X, labels = np.vstack([normal, fault]), np.array(["normal"] * 128 + ["imbalance"] * 128)
    floor = np.array([0.25 * 13.0, 0.25 * 5.0])
    s = fit_scaling(X, ["a", "b"], method="baseline", labels=labels, floor=floor)
    unit = np.maximum(np.sqrt((normal.var(axis=0) + fault.var(axis=0)) / 2), floor)
    np.testing.assert_allclose(s.scale, 1.0 / unit, rtol=1e-14)
    new_machine = s.apply(np.array([[normal[:, 0].mean() * 1.25, 5.0]]))[0, 0]
    assert 0.8 < new_machine < 0.95
    unfloored = fit_scaling(X, ["a", "b"], method="baseline", labels=labels)
    assert unfloored.apply(np.array([[normal[:, 0].mean() * 1.25, 5.0]]))[0, 0] > 3.5
