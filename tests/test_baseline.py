"""The practitioner's spectral baseline (host.baseline) against closed forms; its two
classifiers (nearest centroid, random forest) on the same training windows.

Synthetic records with a known shaft speed (keyphasor pulses exactly once per revolution) and
known order amplitudes; the speed is chosen so a 1.2 s set holds no whole number of
revolutions (24.7 Hz: 29.64 revolutions), i.e. the order frequencies fall between FFT bins and
only a least-squares fit at the keyphasor speed recovers them.
"""

import ast
import sys
from pathlib import Path

import numpy as np
import pytest

from host import baseline as bl
from host.errors import MissingExtra
from host.recording import Recording

FS, WINDOW, SHAFT_HZ = 200.0, 240, 24.7
AMPS = {0.5: 2.0, 1.0: 10.0, 2.0: 4.0, 3.0: 1.5}          # um, per order
PHASES = {0.5: 0.3, 1.0: 1.1, 2.0: -2.0, 3.0: 0.7}


def _record(seconds=14.0, noise=0.0, extra=None, seed=0, amps=AMPS, dc=50.0):
    rng = np.random.default_rng(seed)
    n = int(round(seconds * FS))
    t = np.arange(n) / FS
    theta0 = 0.4                                        # shaft angle at t = 0 (rad)
    y = np.full(n, dc)                                  # DC gap: not a vibration
    for k, a in amps.items():
        y = y + a * np.cos(k * (2 * np.pi * SHAFT_HZ * t + theta0) + PHASES[k])
    if extra is not None:
        y = y + extra(t)
    y1 = y + noise * rng.standard_normal(n)
    y2 = 0.5 * y + noise * rng.standard_normal(n)       # y2: every order at half amplitude
    first = (2 * np.pi - theta0) / (2 * np.pi * SHAFT_HZ)
    kp = np.arange(first, t[-1], 1.0 / SHAFT_HZ)
    return Recording(0.0, FS, y1, y2, kp, metadata={"condition": "normal"})


def _feats(rec):
    return bl.window_features(rec, bl.recall_starts(rec.n, rec.fs, WINDOW), WINDOW)


def _col(name, probe="y1"):
    return bl.FEATURE_NAMES.index(f"{name}({probe})")


ORDER_COLS = ("a0.5x", "a1x", "a2x", "a3x")


def test_baseline_order_amplitudes_noise_free_are_exact():
    x = _feats(_record())
    assert x.shape == (10, 16)
    for name, k in zip(ORDER_COLS, bl.ORDERS):
        np.testing.assert_allclose(x[:, _col(name)], AMPS[k], rtol=1e-9)
        np.testing.assert_allclose(x[:, _col(name, "y2")], AMPS[k] / 2, rtol=1e-9)


def test_baseline_order_amplitudes_with_noise_match_the_closed_form():
    # Tolerance: with white noise of sd s on N samples, the least-squares cos / sin coefficient
    # of one order has sd s * sqrt(2 / N) (the basis is nearly orthogonal over 1.2 s: the
    # closest orders, 0.5X and 1X, are 14.8 cycles apart), and so has the amplitude's error to
    # first order.  s = 0.3, N = 240: 0.027 um.  0.15 um is 5.5 sd, for 80 estimates (10 sets x
    # 4 orders x 2 probes) -- a chance failure below 1e-5 with the fixed seed irrelevant.
    noise = 0.3
    x = _feats(_record(noise=noise, seed=1))
    sd = noise * np.sqrt(2 / WINDOW)
    for probe, gain in (("y1", 1.0), ("y2", 0.5)):
        for name, k in zip(ORDER_COLS, bl.ORDERS):
            err = x[:, _col(name, probe)] - gain * AMPS[k]
            assert np.max(np.abs(err)) < 0.15, (probe, name, err)
            assert abs(np.mean(err)) < 4 * sd / np.sqrt(len(err)) + 0.01, (probe, name)


def test_baseline_nonsync_rms_zero_for_pure_orders_and_sd_for_white_noise():
    pure = _feats(_record())
    assert np.max(pure[:, [_col("nonsync_rms"), _col("nonsync_rms", "y2")]]) < 1e-5
    # White noise of sd s: the fit's residual holds N - 9 of the N degrees of freedom (mean and
    # 4 x cos/sin fitted), so E[nonsync^2] = s^2 (N - 9) / N.  Over 20 sets x 2 probes (40
    # variance estimates with N - 9 = 231 dof each) the pooled RMS has a relative sd of
    # sqrt(2 / (40 * 231)) / 2 = 0.74 %: a 3 % tolerance is 4 sd.
    noise = 0.5
    x = _feats(_record(seconds=26.0, noise=noise, seed=2))
    ns = x[:, [_col("nonsync_rms"), _col("nonsync_rms", "y2")]]
    pooled = np.sqrt(np.mean(ns ** 2))
    assert pooled == pytest.approx(noise * np.sqrt((WINDOW - 9) / WINDOW), rel=0.03)


def test_baseline_band_and_overall_rms():
    # a 90 Hz tone of amplitude 2 inside the 55-100 Hz band: band RMS 2 / sqrt(2).  The orders
    # (12.35 / 24.7 / 49.4 / 74.1 Hz) put 3X (1.5 um) inside the band too: the band holds
    # both tones, RMS sqrt((2^2 + 1.5^2) / 2) (19 bins apart: no cross term through the Hann
    # window); 2X at 49.4 Hz is 6.7 bins (of 0.83 Hz) below 55 Hz, where the Hann window's
    # leakage is below -50 dB.  The Hann periodogram sums a tone's power to well within 1 %
    # over 90 cycles: 1 % tolerance.
    rec = _record(extra=lambda t: 2.0 * np.sin(2 * np.pi * 90.0 * t))
    x = _feats(rec)
    np.testing.assert_allclose(x[:, _col("band_rms")], np.sqrt((2.0 ** 2 + 1.5 ** 2) / 2),
                               rtol=0.01)
    only_low = _feats(_record(amps={0.5: 2.0, 1.0: 10.0}))
    assert np.max(only_low[:, _col("band_rms")]) < 1e-3          # nothing above 55 Hz
    starts = bl.recall_starts(rec.n, rec.fs, WINDOW)
    want = [np.std(rec.y1[s:s + WINDOW]) for s in starts]        # AC level, DC gap left out
    np.testing.assert_allclose(x[:, _col("overall_rms")], want, rtol=1e-12)


def test_baseline_windows_are_the_protocols():
    from host.features import extract
    from host.paper import paper_config, protocol_recordings
    from host.train import SAMPLES_PER_CONDITION, decision_starts, training_starts
    cfg = paper_config("ct")
    # recall: consecutive 240-sample sets after the 2 s settling, 10 per 14 s record, as the
    # protocol's recall (host.features.extract with hop=None) cuts them
    np.testing.assert_array_equal(bl.recall_starts(2800, 200.0, 240), 400 + 240 * np.arange(10))
    np.testing.assert_array_equal(bl.recall_starts(2800, 200.0, 240), decision_starts(2800, cfg))
    training, _ = protocol_recordings("rotor-kit", seed=1, restarts=0)
    assert extract(training[:1], cfg).x.shape[0] == 10
    # training: the protocol's 128 windows per condition, at host.train's window starts
    x, labels = bl.features(training, cfg.window, training=True)
    assert x.shape == (SAMPLES_PER_CONDITION * len(training), 16)
    assert {c: int(np.sum(labels == c)) for c in set(labels)} == \
        {r.metadata["condition"]: SAMPLES_PER_CONDITION for r in training}
    first = training_starts(training, cfg)[0]
    np.testing.assert_array_equal(x[:len(first)], bl.window_features(training[0], first,
                                                                     cfg.window))


def test_baseline_training_share_per_record_of_a_condition():
    # a condition with R records: ceil(128 / R) windows from each, spread through each record
    recs = [_record(), _record(seconds=20.0), _record()]
    recs[2].metadata = {"condition": "imbalance"}
    x, labels = bl.features(recs, WINDOW, training=True)
    assert np.sum(labels == "normal") == 128 and np.sum(labels == "imbalance") == 128
    assert x.shape == (256, 16)


def test_baseline_nearest_centroid_z_scored_on_training_only():
    rng = np.random.default_rng(3)
    # feature 0: huge spread, no information; feature 1: small, separates the classes.  Without
    # the z-score feature 0 would decide.
    a = np.column_stack([1e6 * rng.standard_normal(50), 0.0 + 0.01 * rng.standard_normal(50)])
    b = np.column_stack([1e6 * rng.standard_normal(50), 1.0 + 0.01 * rng.standard_normal(50)])
    x = np.vstack([a, b])
    labels = np.array(["normal"] * 50 + ["imbalance"] * 50)
    model = bl.fit(x, labels)
    np.testing.assert_allclose(model.mean, x.mean(axis=0))
    np.testing.assert_allclose(model.scale, x.std(axis=0))
    assert model.labels == ("normal", "imbalance")
    test = np.column_stack([1e6 * rng.standard_normal(40), np.repeat([0.0, 1.0], 20)])
    np.testing.assert_array_equal(model.predict(test), ["normal"] * 20 + ["imbalance"] * 20)
    # a constant feature gets scale 1, not a division by zero
    assert bl.fit(np.column_stack([x, np.ones(100)]), labels).scale[-1] == 1.0


def test_baseline_run_on_synthetic_conditions():
    def rec(amp1, seed, restart):
        r = _record(noise=0.3, seed=seed, amps={**AMPS, 1.0: amp1})
        r.metadata = {"condition": {10.0: "normal", 20.0: "imbalance"}[amp1], "restart": restart}
        return r
    training = [rec(10.0, 1, 0), rec(20.0, 2, 0)]
    recall = [rec(10.0, 3, 1), rec(20.0, 4, 1)]
    res = bl.run_baseline(training, recall, window=WINDOW)
    for name in bl.CLASSIFIERS:
        one = getattr(res, name)
        assert one.labels == ("normal", "imbalance") and one.accuracy == 1.0, name
        np.testing.assert_array_equal(one.confusion, [[10, 0], [0, 10]])
    assert res.best == ("centroid", res.centroid)              # a tie: the nearest centroid


def test_baseline_is_independent_of_the_projects_kernels():
    tree = ast.parse(Path(bl.__file__).read_text(encoding="utf-8"))
    mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    mods |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not {m for m in mods if m.split(".")[0] in ("dsp", "firmware_model")}, mods


def _labelled(condition, seed, restart=0, **kw):
    r = _record(noise=0.3, seed=seed, **kw)
    r.metadata = {"condition": condition, "restart": restart}
    return r


def test_baseline_dc_is_the_set_mean():
    # DC 50 um with orders that fill no whole number of periods in a set: the set's mean is not
    # exactly 50 (each order leaks at most A / (N sin(pi k f / fs)), 0.23 um summed over the four
    # here), so the feature must be the mean of the samples, not the gap put in.
    rec = _record(noise=0.3, seed=5)
    x = _feats(rec)
    starts = bl.recall_starts(rec.n, rec.fs, WINDOW)
    for probe, y, dc in (("y1", rec.y1, 50.0), ("y2", rec.y2, 25.0)):
        want = [np.mean(y[s:s + WINDOW]) for s in starts]
        np.testing.assert_allclose(x[:, _col("dc", probe)], want, rtol=1e-12)
        assert np.max(np.abs(x[:, _col("dc", probe)] - dc)) < 0.3
    assert bl.FEATURE_NAMES[-1] == "dc(y2)" and len(bl.FEATURE_NAMES) == 16


def test_baseline_dc_separates_a_centreline_shift_the_other_features_cannot_see():
    # the same vibration, the shaft 3 um further from probe 1 (and 1.5 um from probe 2): every
    # AC feature is shift-invariant, only dc moves, by exactly the shift
    base, shifted = _record(noise=0.3, seed=6), _record(noise=0.3, seed=6, dc=53.0)
    d = _feats(shifted) - _feats(base)
    dc = [_col("dc"), _col("dc", "y2")]
    np.testing.assert_allclose(d[:, dc], np.tile([3.0, 1.5], (len(d), 1)), rtol=1e-9)
    np.testing.assert_allclose(np.delete(d, dc, axis=1), 0.0, atol=1e-9)
    training = [_labelled("normal", 1), _labelled("misalignment", 2, dc=53.0)]
    recall = [_labelled("normal", 3, 1), _labelled("misalignment", 4, 1, dc=53.0)]
    res = bl.run_baseline(training, recall, window=WINDOW)
    # the forest splits on dc alone; the centroid's distance also sums 14 z-scored noise
    # dimensions (19 of the 20 sets here)
    assert res.forest.accuracy == 1.0 and res.centroid.accuracy >= 0.9
    # without dc the two conditions are the same noise: no better than a coin
    x_train, y_train = bl.features(training, WINDOW, training=True)
    x, true = bl.features(recall, WINDOW)
    blind = bl.fit(np.delete(x_train, dc, axis=1), y_train).predict(np.delete(x, dc, axis=1))
    assert np.mean(blind == true) <= 0.75


def _overlapping(seed=0, n=200):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 3)) + np.repeat([[0.0, 0, 0], [0.7, 0, 0]], n // 2, axis=0)
    return x, np.repeat(["normal", "imbalance"], n // 2)


def test_baseline_forest_is_reproducible_for_a_fixed_seed():
    x, labels = _overlapping()
    test = np.random.default_rng(9).standard_normal((100, 3))
    p = [bl.fit_forest(x, labels, seed=s).predict_proba(test) for s in (7, 7, 8)]
    np.testing.assert_array_equal(p[0], p[1])
    assert not np.array_equal(p[0], p[2])                 # the seed is what fixes it
    forest = bl.fit_forest(x, labels, seed=7)
    assert forest.n_estimators == bl.FOREST_PARAMS["n_estimators"] == 300
    training = [_labelled("normal", 1), _labelled("imbalance", 2, amps={**AMPS, 1.0: 10.5})]
    recall = [_labelled("normal", 3, 1), _labelled("imbalance", 4, 1, amps={**AMPS, 1.0: 10.5})]
    runs = [bl.run_baseline(training, recall, window=WINDOW, seed=3) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].forest.predicted, runs[1].forest.predicted)


def test_baseline_both_classifiers_train_on_the_training_windows_only(monkeypatch):
    from sklearn.ensemble import RandomForestClassifier
    seen = {}
    forest_fit, centroid_fit = RandomForestClassifier.fit, bl.fit

    def spy_forest(self, x, y, *a, **kw):
        seen["forest"] = (np.array(x), np.array(y))
        return forest_fit(self, x, y, *a, **kw)

    def spy_centroid(x, y):
        seen["centroid"] = (np.array(x), np.array(y))
        return centroid_fit(x, y)
    monkeypatch.setattr(RandomForestClassifier, "fit", spy_forest)
    monkeypatch.setattr(bl, "fit", spy_centroid)
    training = [_labelled("normal", 1), _labelled("imbalance", 2, amps={**AMPS, 1.0: 20.0})]
    recall = [_labelled("normal", 3, 1), _labelled("imbalance", 4, 1, amps={**AMPS, 1.0: 20.0})]
    bl.run_baseline(training, recall, window=WINDOW)
    x_train, y_train = bl.features(training, WINDOW, training=True)
    x_recall, _ = bl.features(recall, WINDOW)
    for name in bl.CLASSIFIERS:
        x, y = seen[name]
        np.testing.assert_array_equal(x, x_train, err_msg=name)
        np.testing.assert_array_equal(y, y_train, err_msg=name)
        assert not any((x == row).all(axis=1).any() for row in x_recall), name


def test_baseline_best_is_the_higher_accuracy():
    def result(correct):
        true = np.array(["normal"] * 10)
        return bl.BaselineResult.of(("normal", "looseness"), true,
                                    np.array(["normal"] * correct + ["looseness"] * (10 - correct)))
    assert bl.Baselines(result(7), result(9)).best[0] == "forest"
    assert bl.Baselines(result(9), result(7)).best[0] == "centroid"
    runs = [bl.Baselines(result(9), result(6)), bl.Baselines(result(5), result(10))]
    s = bl.summarise((1, 2), runs)
    assert s["centroid"]["accuracy_per_seed"] == [0.9, 0.5] and s["forest"]["worst_seed"] == 1
    assert s["best"] == "forest"                          # mean 0.8 against 0.7


def test_baseline_forest_without_sklearn_is_missing_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "sklearn", None)
    monkeypatch.setitem(sys.modules, "sklearn.ensemble", None)
    x, labels = _overlapping()
    with pytest.raises(MissingExtra) as info:
        bl.fit_forest(x, labels, seed=1)
    assert info.value.extra == "baseline"
    assert str(info.value) == ("the random-forest baseline needs the 'baseline' extra: "
                               "pip install 'rotorfdi[baseline]'")


def _fake_protocol(calls):
    def protocol_recordings(rig, *, seed, restarts, **sim):
        calls.append({"rig": rig, "seed": seed, "restarts": restarts, **sim})
        imb = {**AMPS, 1.0: 20.0}
        return ([_labelled("normal", seed), _labelled("imbalance", seed + 50, amps=imb)],
                [_labelled(c, seed + 100 * r + k, r, amps=a) for r in range(1, restarts + 1)
                 for k, (c, a) in enumerate((("normal", AMPS), ("imbalance", imb)))])
    return protocol_recordings


def test_bench_baseline_reports_both_and_forwards_the_sim_settings(monkeypatch):
    from benchmarks import baseline as bench
    calls = []
    monkeypatch.setattr(bench, "protocol_recordings", _fake_protocol(calls))
    res = bench.measure("fan", (1, 2), 2, variation="plant", physics="ross")
    assert calls == [{"rig": "fan", "seed": s, "restarts": 2, "variation": "plant",
                      "physics": "ross"} for s in (1, 2)]
    assert (res["variation"], res["physics"]) == ("plant", "ross")
    assert res["labels"] == ["normal", "imbalance"] and res["features"] == list(bl.FEATURE_NAMES)
    for name in bl.CLASSIFIERS:
        r = res[name]
        assert r["accuracy_per_seed"] == [1.0, 1.0] and r["accuracy_sd"] == 0.0
        assert r["confusion_per_seed"] == [[[20, 0], [0, 20]]] * 2
    assert res["best"] == "centroid"


def test_bench_baseline_without_sklearn_is_one_line_exit_1(monkeypatch, capsys):
    from benchmarks import baseline as bench
    from host.cli import main
    monkeypatch.setattr(bench, "protocol_recordings", _fake_protocol([]))
    monkeypatch.setitem(sys.modules, "sklearn", None)
    monkeypatch.setitem(sys.modules, "sklearn.ensemble", None)
    assert main(["bench", "baseline", "--seeds", "1", "--restarts", "1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["rotorfdi bench: error: the random-forest baseline needs the 'baseline' "
                   "extra: pip install 'rotorfdi[baseline]'"]
