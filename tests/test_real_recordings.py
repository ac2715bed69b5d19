"""Real recordings end to end (issue 26 item 4), on small synthetic files in the public layouts:
the data sets' own classes at import, the ADC range chosen from the training signals and
carried to recall, a probe flat after the ADC refused at training, the phase features left out
for a synthesised keyphasor, a training below 90 % refused without a tables file, and bad input
named.  No test reads a real data set."""

import numpy as np
import pytest
from scipy import io

from firmware_model.loader import load_tables
from firmware_model.tables import patch_header
from firmware_model.undecided import flat_features
from host.acquisition import choose_range
from host.cli import main
from host.evaluate import evaluate
from host.features import default_config, extract
from host.phase_features import phase_features
from host.recording import Recording, read_recording, write_recording
from host.train import export, train

FS, RPM = 200.0, 1500.0


def _mat(path, number, seconds=1.0, rpm=1797.0, amp_g=0.05):
    t = np.arange(int(seconds * 12_000)) / 12_000
    acc = (amp_g * np.sin(2 * np.pi * 29.95 * t))[:, None]
    io.savemat(path, {f"X{number:03d}_DE_time": acc, f"X{number:03d}_FE_time": acc,
                      f"X{number:03d}RPM": rpm})
    return path


@pytest.mark.parametrize("number, condition", [(97, "normal"), (105, "inner-race"),
                                               (118, "ball"), (130, "outer-race"),
                                               (3005, "ball"), (212, "inner-race")])
def test_cwru_file_number_gives_the_class(tmp_path, capsys, number, condition):
    out = tmp_path / "rec.csv"
    assert main(["import", "cwru", str(_mat(tmp_path / f"{number}_0.mat", number)),
                 "--out", str(out)]) == 0
    rec = read_recording(out)
    assert rec.metadata["condition"] == condition and rec.metadata["cwru_file"] == str(number)
    assert f"condition {condition}" in capsys.readouterr().out


def test_cwru_number_outside_the_set_needs_condition_and_the_option_overrides(tmp_path, capsys):
    src, out = _mat(tmp_path / "109.mat", 109), tmp_path / "rec.csv"   # a 48 kHz set number
    assert main(["import", "cwru", str(src), "--out", str(out)]) == 0
    assert "condition" not in read_recording(out).metadata
    assert "no condition (give --condition" in capsys.readouterr().out
    assert main(["import", "cwru", str(src), "--condition", "outer-race", "--out", str(out)]) == 0
    assert read_recording(out).metadata["condition"] == "outer-race"


def _mafaulda(path, seconds=0.2):
    path.parent.mkdir(parents=True)
    t = np.arange(int(seconds * 50_000)) / 50_000
    tach = ((t * 25) % 1 < 0.2) * 5.0
    np.savetxt(path, np.column_stack([tach] + [0.01 * np.sin(2 * np.pi * 25 * t)] * 7),
               delimiter=",", fmt="%.6g")
    return path


@pytest.mark.parametrize("folders, condition, bearing", [
    ("normal", "normal", None), ("imbalance/10g", "imbalance", None),
    ("horizontal-misalignment/0.5mm", "horizontal-misalignment", None),
    ("vertical-misalignment/1.9mm", "vertical-misalignment", None),
    ("underhang/outer_race/6g", "outer-race", "underhang"),
    ("overhang/cage_fault/0g", "cage", "overhang"),
    ("overhang/ball_fault/20g", "ball", "overhang")])
def test_mafaulda_folders_give_the_class(tmp_path, folders, condition, bearing):
    src, out = _mafaulda(tmp_path / folders / "25.0.csv"), tmp_path / "rec.csv"
    assert main(["import", "mafaulda", str(src), "--out", str(out)]) == 0
    meta = read_recording(out).metadata
    assert meta["condition"] == condition and meta.get("bearing") == bearing


def test_span_cuts_two_halves_of_one_signal(tmp_path):
    src = _mat(tmp_path / "105.mat", 105, seconds=3.0)
    whole, a, b = (tmp_path / f"{n}.csv" for n in ("whole", "a", "b"))
    assert main(["import", "cwru", str(src), "--out", str(whole)]) == 0
    assert main(["import", "cwru", str(src), "--span", "0:0.5", "--out", str(a)]) == 0
    assert main(["import", "cwru", str(src), "--span", "0.5:1", "--out", str(b)]) == 0
    w, ra, rb = (read_recording(p) for p in (whole, a, b))
    assert ra.n + rb.n == w.n and rb.t0 == pytest.approx(ra.n / w.fs)
    np.testing.assert_allclose(np.r_[ra.y1, rb.y1], w.y1, atol=1e-6)
    np.testing.assert_allclose(np.r_[ra.keyphasor, rb.keyphasor], w.keyphasor, atol=1e-9)
    assert rb.metadata["span"] == "0.5:1"


def _rotor(tmp_path, name, condition, amp_um, *, seconds=8.0, seed=0, synthesised=False):
    """Probes with a 1X of amp_um (and an eighth of it at 2X) plus 2 % noise, real pulses."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * FS)) / FS
    w = 2 * np.pi * RPM / 60
    y1 = amp_um * np.cos(w * t) + amp_um / 8 * np.cos(2 * w * t) + rng.normal(0, 0.02, t.size)
    y2 = amp_um * np.sin(w * t) + rng.normal(0, 0.02, t.size)
    meta = {"condition": condition, "path": name}
    if synthesised:
        meta["keyphasor"] = "synthesised from RPM, arbitrary zero: 1X phase meaningless"
    rec = Recording(0.0, FS, y1, y2, np.arange(0.01, seconds - 0.01, 60 / RPM), meta)
    write_recording(rec, tmp_path / name)
    return rec


def test_adc_range_from_the_training_peak_is_carried_to_recall(tmp_path):
    """Probes of 0.3 and 0.6 um (an integrated accelerometer's size): a window std below the
    card's own step of 0.62 um, many steps of the range chosen from them."""
    recs = [_rotor(tmp_path, "n.csv", "normal", 0.3), _rotor(tmp_path, "i.csv", "imbalance", 0.6)]
    chosen = choose_range(recs)
    peak = max(np.abs(np.r_[r.y1, r.y2]).max() for r in recs)      # ~0.7 um
    assert chosen.range_um == 2.0 and 2 * peak <= 2.0 and "peak" in chosen.how
    cfg = default_config("ct", window=240, adc_range_um=chosen.range_um)
    image = export(train(recs, cfg), "float64")
    tables = load_tables(image)
    assert tables.config.adc_range_um == 2.0
    tests = [_rotor(tmp_path, "n2.csv", "normal", 0.3, seed=5),
             _rotor(tmp_path, "i2.csv", "imbalance", 0.6, seed=6)]
    ev = evaluate(tables, tests)
    assert int(ev.undecided.sum()) == 0 and ev.accuracy == 1.0
    # the firmware's own acquisition (firmware_model.target) reads at the tables' range: the
    # window std of y1 is the signal's within a few of its 0.001 um steps
    std_y1 = extract(tests[:1], tables.config).x[:, flat_features(tables.config)[0]]
    np.testing.assert_allclose(std_y1, np.std(tests[0].y1[400:]), rtol=0.05)
    # the same tables read through the card's own range (+-1270.6 um, 0.62 um a step): flat
    card = load_tables(patch_header(image, adc_range_um=0.0))
    assert evaluate(card, tests).undecided.sum() == len(ev.true)


def test_sensor_chain_in_the_metadata_keeps_the_cards_range(tmp_path):
    rec = _rotor(tmp_path, "n.csv", "normal", 1.0)
    rec.metadata.update(adc_full_scale_v="10", probe_sensitivity_v_per_mm="7.87")
    assert choose_range([rec]).range_um == 0.0
    assert choose_range([rec], 20.0).range_um == 20.0
    with pytest.raises(ValueError, match="--adc-full-scale-um"):
        choose_range([rec], -1.0)


def test_train_refuses_a_probe_flat_after_the_adc_naming_recording_and_probe(tmp_path, capsys):
    _rotor(tmp_path, "n.csv", "normal", 0.2)
    _rotor(tmp_path, "i.csv", "imbalance", 0.4)
    out = tmp_path / "t.rfdi"
    assert main(["train", str(tmp_path / "n.csv"), str(tmp_path / "i.csv"), "--out", str(out),
                 "--adc-full-scale-um", "1270.6"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "n.csv" in err[0] and "field 'y1_um'" in err[0]
    assert "flat after the ADC" in err[0] and not out.exists()


def test_synthesised_keyphasor_leaves_the_phase_features_out(tmp_path):
    cfg = default_config("dt", window=240)
    assert set(phase_features(cfg)) == {f"{s}(b{j}_{p})" for s in ("mean", "std")
                                        for j in (1, 2) for p in (1, 2)}
    assert phase_features(default_config("ct", window=240)) == ()
    real = [_rotor(tmp_path, "n.csv", "normal", 1.0), _rotor(tmp_path, "i.csv", "imbalance", 3.0)]
    synth = [_rotor(tmp_path, "n.csv", "normal", 1.0, synthesised=True),
             _rotor(tmp_path, "i.csv", "imbalance", 3.0, synthesised=True)]
    with_kp, without = train(real, cfg), train(synth, cfg)
    assert with_kp.excluded == () and set(with_kp.selection.names) & set(phase_features(cfg))
    assert without.excluded == phase_features(cfg) and without.synthesised == ("n.csv", "i.csv")
    assert not set(without.selection.names) & set(phase_features(cfg))


def test_training_below_90_percent_fails_with_its_reason_and_writes_nothing(tmp_path, capsys):
    paths = [tmp_path / n for n in ("n.csv", "i.csv", "m.csv")]
    _rotor(tmp_path, "n.csv", "normal", 1.0)
    _rotor(tmp_path, "i.csv", "imbalance", 3.0, seed=1)
    _rotor(tmp_path, "m.csv", "misalignment", 3.0, seed=2)     # the same machine as imbalance
    out = tmp_path / "t.rfdi"
    assert main(["train", *map(str, paths), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "training failed" in err[0] and "below 90%" in err[0]
    assert "misalignment called imbalance" in err[0] or "imbalance called misalignment" in err[0]
    assert not out.exists() and not list(tmp_path.glob("*.rfdi*"))


@pytest.mark.parametrize("content, field", [({"X105_FE_time": np.zeros((10, 1))}, "X###_DE_time"),
                                            ({"X105_DE_time": np.zeros((10, 1))}, "RPM")])
def test_cwru_bad_file_is_one_line_naming_file_and_field(tmp_path, capsys, content, field):
    io.savemat(tmp_path / "105.mat", content)
    out = tmp_path / "r.csv"
    assert main(["import", "cwru", str(tmp_path / "105.mat"), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "105.mat" in err[0] and f"field '{field}'" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("argv, word", [(["import", "cwru", "X.mat", "--span", "0.5:0.2"],
                                         "--span"),
                                        (["import", "cwru", "X.mat", "--span", "half"], "--span"),
                                        (["train", "R.csv", "--adc-full-scale-um", "-1"],
                                         "--adc-full-scale-um")])
def test_bad_options_are_usage_errors_naming_the_option(tmp_path, capsys, argv, word):
    _mat(tmp_path / "X.mat", 105)
    _rotor(tmp_path, "R.csv", "normal", 1.0)
    argv = [str(tmp_path / a) if a in ("X.mat", "R.csv") else a for a in argv]
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0] and not (tmp_path / "o").exists()
