"""Importers: decimation with anti-alias filter, tach pulse detection, the three layouts."""

import numpy as np
import pytest
from scipy import io

from host.errors import RecordingError
from host.importers import decimate, detect_pulses, import_cwru, import_generic_csv, import_mafaulda
from host.recording import read_recording, write_recording


def tone_amplitude(x, fs, f0):
    """Amplitude of the tone at f0 (on a bin) by projection."""
    t = np.arange(x.shape[0]) / fs
    return abs(2 * np.mean(x * np.exp(-2j * np.pi * f0 * t)))


def tach_wave(t, first, period, rise=40e-6, width=0.1):
    """Photo-switch pulses of 5 V with a linear rise; mid-level crossing at t_k + rise/2."""
    phase = np.mod(t - first, period)
    up = np.clip(phase / rise, 0, 1) * (phase < width * period)
    return 5.0 * up


def test_decimate_keeps_pass_band_and_removes_alias():
    fs_in, fs = 50_000.0, 200.0
    t = np.arange(int(2 * fs_in)) / fs_in
    x = np.sin(2 * np.pi * 60 * t) + np.sin(2 * np.pi * 150 * t)   # 150 Hz would alias to 50
    y = decimate(x, fs_in, fs)
    assert y.shape[0] == 400
    core = y[50:350]
    assert abs(tone_amplitude(core, fs, 60) - 1) < 2e-3
    assert tone_amplitude(core, fs, 50) < 1e-3


def test_detect_pulses_interpolates_sub_sample_times_and_debounces():
    fs = 50_000.0
    t = np.arange(int(fs)) / fs
    truth = 0.01371 + np.arange(25) / 25.0
    wave = tach_wave(t, 0.01371, 0.04) + np.random.default_rng(0).normal(0, 0.02, t.size)
    wave[5000:5003] = 5.0                                          # a glitch, debounced
    got = detect_pulses(wave, fs)
    np.testing.assert_allclose(got, truth + 20e-6, atol=2e-6)


def write_mafaulda(path, seconds=1.0):
    fs = 50_000.0
    t = np.arange(int(seconds * fs)) / fs
    acc = 2.0 * np.sin(2 * np.pi * 25 * t)                          # m/s^2
    volts = acc / 9.80665 * 0.1
    cols = [tach_wave(t, 0.005, 0.04)] + [volts] * 7
    np.savetxt(path, np.column_stack(cols), delimiter=",", fmt="%.7g")


def test_mafaulda_layout_imports_to_a_valid_recording(tmp_path):
    folder = tmp_path / "imbalance" / "10g"
    folder.mkdir(parents=True)
    path = folder / "25.0.csv"
    write_mafaulda(path)
    rec = import_mafaulda(path)
    assert rec.fs == 200.0 and rec.n == 200 and rec.metadata["condition"] == "imbalance"
    want_um = 2.0 / (2 * np.pi * 25) ** 2 * 1e6
    assert abs(tone_amplitude(rec.y1[20:180], 200.0, 25) / want_um - 1) < 0.01
    np.testing.assert_allclose(np.diff(rec.keyphasor), 0.04, atol=1e-6)
    back = read_recording(write_recording(rec, tmp_path / "out.csv"))
    assert back.n == rec.n and back.keyphasor.size == rec.keyphasor.size


def test_cwru_mat_uses_rpm_and_flags_phase(tmp_path):
    fs = 12_000.0
    t = np.arange(int(2 * fs)) / fs
    acc_g = (0.05 * np.sin(2 * np.pi * 29.95 * t))[:, None]
    path = tmp_path / "97.mat"
    io.savemat(path, {"X097_DE_time": acc_g, "X097_FE_time": acc_g, "X097RPM": 1797.0})
    rec = import_cwru(path)
    np.testing.assert_allclose(np.diff(rec.keyphasor), 60 / 1797, rtol=1e-9)
    assert "meaningless" in rec.metadata["keyphasor"] and rec.n == 400
    io.savemat(tmp_path / "norpm.mat", {"X098_DE_time": acc_g})
    with pytest.raises(RecordingError, match="RPM"):
        import_cwru(tmp_path / "norpm.mat")


def test_generic_csv_with_mapping_and_bad_line(tmp_path):
    fs = 1000.0
    t = np.arange(2000) / fs
    x_mm = 0.05 * np.cos(2 * np.pi * 25 * t)
    table = np.column_stack([t, x_mm, -x_mm, tach_wave(t, 0.002, 0.04, rise=1e-3)])
    path = tmp_path / "probe.csv"
    np.savetxt(path, table, delimiter=",", header="time,x,y,tach", comments="", fmt="%.9g")
    rec = import_generic_csv(path, fs_in=fs, mapping={"y1": 2, "y2": 3, "tach": 4},
                             scale_to_um=1000.0, skip_rows=1)
    assert abs(tone_amplitude(rec.y1[40:360], 200.0, 25) / 50.0 - 1) < 0.01
    np.testing.assert_allclose(np.diff(rec.keyphasor), 0.04, atol=1e-6)
    lines = path.read_text().split("\n")
    lines[7] = "0.006,abc,1,0"
    path.write_text("\n".join(lines))
    with pytest.raises(RecordingError, match="not a number") as err:
        import_generic_csv(path, fs_in=fs, mapping={"y1": 2, "y2": 3}, skip_rows=1)
    assert err.value.line == 8
