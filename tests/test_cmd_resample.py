"""`rotorfdi resample`: the probes through the importers' resampler, the keyphasor times kept;
a 500 Hz recording resampled to 200 Hz runs on 200 Hz tables, unresampled it is refused with a
pointer to this command."""

import numpy as np
import pytest

from host.cli import main
from host.recording import Recording, read_recording, write_recording

A, B = 20.0, 5.0            # um: the 25 Hz tone kept, the out-of-band tone removed
PULSES = 0.013_717_3 + np.arange(100) / 25.0      # s: once per revolution, off any sample grid


def _tones(path, fs, seconds=4.0, f_out=150.0):
    """y1 = A cos(2 pi 25 t) + B cos(2 pi f_out t), y2 = A sin(2 pi 25 t), keyphasor PULSES."""
    t = np.arange(int(seconds * fs)) / fs
    rec = Recording(0.0, fs, A * np.cos(2 * np.pi * 25 * t) + B * np.cos(2 * np.pi * f_out * t),
                    A * np.sin(2 * np.pi * 25 * t), PULSES[PULSES <= t[-1]],
                    {"condition": "normal", "restart": "1"})
    write_recording(rec, path)


@pytest.mark.parametrize("fs_in, f_out", [(500.0, 150.0), (100.0, 30.0)])
def test_resample_filters_the_probes_and_keeps_the_pulse_times(tmp_path, capsys, fs_in, f_out):
    """Down 500 -> 200 Hz: a 150 Hz tone (it would alias to 50 Hz) is removed.  Up 100 -> 200
    Hz: the images of the 25 and 30 Hz tones (at 75 and 70 Hz) are removed, the 30 Hz tone (in
    the source's pass band, to 40 Hz) is kept.  The 25 Hz tone stays; the keyphasor times are
    the source file's exactly."""
    src, out = tmp_path / "src.csv", tmp_path / "out.csv"
    _tones(src, fs_in, f_out=f_out)
    assert main(["resample", str(src), "--fs", "200", "--out", str(out)]) == 0
    assert "keyphasor pulses kept" in capsys.readouterr().out
    rec = read_recording(out)
    assert rec.fs == 200.0 and rec.n == 800 and rec.metadata["resampled_from_hz"] == f"{fs_in:g}"
    assert rec.metadata["condition"] == "normal"
    # the pulse times come through as written in the source file (9 decimals), untouched
    np.testing.assert_array_equal(rec.keyphasor, read_recording(src).keyphasor)
    want_1 = A * np.cos(2 * np.pi * 25 * rec.t)
    if f_out < 100.0:
        want_1 += B * np.cos(2 * np.pi * f_out * rec.t)
    inner = slice(40, -40)       # the filter's half-length is < 0.2 s (40 samples) at both ends
    # Kaiser design for 60 dB: pass-band ripple and stop-band gain delta = 1e-3, so the error is
    # at most delta x (A + B) = 0.025 um (measured 0.0028 down, 0.0033 up)
    err = max(np.max(np.abs(rec.y1[inner] - want_1[inner])),
              np.max(np.abs(rec.y2[inner] - A * np.sin(2 * np.pi * 25 * rec.t[inner]))))
    assert err < 1e-3 * (A + B)


@pytest.fixture(scope="module")
def tables_200(tmp_path_factory):
    """CT tables trained on 200 Hz restart-0 simulations of the rotor kit."""
    out = tmp_path_factory.mktemp("t200")
    assert main(["simulate", "--rig", "rotor-kit", "--all-conditions", "--restarts", "0",
                 "--seconds", "4.5", "--seed", "3", "--out", str(out / "rec")]) == 0
    assert main(["train", str(out / "rec"), "--epochs", "2", "--out", str(out / "t.rfdi")]) == 0
    return out / "t.rfdi"


def test_a_500_hz_recording_resampled_to_200_hz_runs(tables_200, tmp_path, capsys):
    fast, slow = tmp_path / "imb500.csv", tmp_path / "imb200.csv"
    assert main(["simulate", "--rig", "rotor-kit", "--condition", "imbalance", "--rate", "500",
                 "--seconds", "4.5", "--seed", "7", "--restart", "1", "--out", str(fast)]) == 0
    capsys.readouterr()
    for cmd in (["run", "--tables", str(tables_200), str(fast)],
                ["run", "--tables", str(tables_200), "--rate", "500", str(fast)],
                ["evaluate", "--tables", str(tables_200), str(fast)]):
        assert main(cmd) == 1
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and "%|" not in ln]
        assert len(err) == 1 and "imb500.csv" in err[0] and "500 Hz" in err[0]
        assert "rotorfdi resample" in err[0] and "--fs 200" in err[0]
    assert main(["resample", str(fast), "--fs", "200", "--out", str(slow)]) == 0
    np.testing.assert_array_equal(read_recording(slow).keyphasor, read_recording(fast).keyphasor)
    capsys.readouterr()
    assert main(["run", "--tables", str(tables_200), str(slow), "--json"]) == 0
    assert main(["evaluate", "--tables", str(tables_200), str(slow)]) == 0
    assert "2 windows from 1 recordings" in capsys.readouterr().out


def test_resample_refuses_a_non_positive_rate(tmp_path, capsys):
    src = tmp_path / "src.csv"
    _tones(src, 500.0)
    assert main(["resample", str(src), "--fs", "0", "--out", str(tmp_path / "o.csv")]) == 2
    assert "--fs must be positive" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()
