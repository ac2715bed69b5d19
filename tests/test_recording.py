"""Recording files: round trip, and each bad file gives an error naming file and line."""

import numpy as np
import pytest

from host.errors import RecordingError
from host.recording import Recording, pulse_rows, read_recording, write_recording


def make_recording(n=50, fs=200.0):
    rng = np.random.default_rng(4)
    kp = 0.0123 + np.arange(0, n / fs - 0.02, 0.04)       # 25 rev/s, sub-sample times
    return Recording(t0=0.0, fs=fs, y1=rng.normal(0, 20, n), y2=rng.normal(0, 20, n),
                     keyphasor=kp, metadata={"rig": "rotor-kit", "condition": "normal",
                                             "seed": "1", "restart": "0"})


@pytest.fixture()
def good_file(tmp_path):
    return write_recording(make_recording(), tmp_path / "rec.csv")


def test_round_trip_keeps_values_metadata_and_bytes(good_file, tmp_path):
    rec = make_recording()
    back = read_recording(good_file)
    np.testing.assert_allclose(back.y1, rec.y1, atol=5e-7)
    np.testing.assert_allclose(back.y2, rec.y2, atol=5e-7)
    np.testing.assert_allclose(back.keyphasor, rec.keyphasor, atol=5e-10)
    assert back.fs == rec.fs and back.t0 == rec.t0 and back.metadata == rec.metadata
    again = write_recording(back, tmp_path / "again.csv")
    assert again.read_bytes() == good_file.read_bytes()


def test_pulse_is_stored_on_the_row_of_its_sample_interval():
    rows = pulse_rows(np.array([0.0, 0.004999, 0.005, 0.0050001]), 0.0, 200.0)
    assert rows.tolist() == [0, 1, 1, 2]


def edit(path, lineno, new):
    """Replace 1-based line ``lineno`` of the file (None deletes it)."""
    lines = path.read_text().split("\n")
    if new is None:
        del lines[lineno - 1]
    else:
        lines[lineno - 1] = new(lines[lineno - 1]) if callable(new) else new
    path.write_text("\n".join(lines))
    return path


def data_line(path, k):
    """1-based file line number of data row k."""
    lines = path.read_text().split("\n")
    return next(i for i, s in enumerate(lines) if s.startswith("t_s,")) + 2 + k


def expect(path, line, text):
    with pytest.raises(RecordingError, match=text) as err:
        read_recording(path)
    assert err.value.path == str(path) and err.value.line == line
    assert str(err.value).startswith(f"{path}:{line}" if line else str(path))


def test_truncated_row(good_file):
    k = data_line(good_file, 10)
    expect(edit(good_file, k, lambda s: s[: s.index(",") + 3]), k, "truncated")


def test_truncated_file_last_row_cut(good_file):
    text = good_file.read_text().rstrip("\n")
    good_file.write_text(text[: text.rindex(",", 0, text.rindex(",")) - 2])
    lines = good_file.read_text().split("\n")
    expect(good_file, len(lines), "truncated")


def test_nan_value(good_file):
    k = data_line(good_file, 5)
    expect(edit(good_file, k, lambda s: s.replace(s.split(",")[2], "nan", 1)), k, "non-finite")


def test_missing_column(good_file):
    k = data_line(good_file, 0) - 1
    expect(edit(good_file, k, "t_s,y1_um,kp,kp_t_s"), k, "missing column 'y2_um'")


def test_wrong_header_and_version(good_file):
    expect(edit(good_file, 1, "# rotorfdi-recording: 2"), 1, "version 1")


def test_unknown_units(good_file):
    lines = good_file.read_text().split("\n")
    k = next(i for i, s in enumerate(lines, 1) if s.startswith("# displacement_unit"))
    with pytest.raises(RecordingError, match="unknown displacement unit") as err:
        read_recording(edit(good_file, k, "# displacement_unit: mil"))
    assert err.value.field == "displacement_unit" and str(good_file) in str(err.value)


def test_non_monotonic_keyphasor(good_file):
    rows = [data_line(good_file, k) for k in pulse_rows(make_recording().keyphasor, 0.0, 200.0)]
    first = good_file.read_text().split("\n")[rows[0] - 1].split(",")[-1]
    edit(good_file, rows[1], lambda s: s.rsplit(",", 1)[0] + "," + first)
    expect(good_file, rows[1], "non-monotonic")


def test_gap_in_time(good_file):
    k = data_line(good_file, 20)
    expect(edit(good_file, k, None), k, "gap")


def test_wrong_rate(good_file):
    edit(good_file, 2, "# sample_rate_hz: 100")
    expect(good_file, data_line(good_file, 1), "wrong rate")


def test_clipped_recording_is_flagged_or_rejected(tmp_path):
    rec = make_recording()
    rec.metadata["adc_clipped_y1"] = "3"
    path = write_recording(rec, tmp_path / "clip.csv")
    assert read_recording(path).metadata["adc_clipped_y1"] == "3"
    with pytest.raises(RecordingError, match="clipped") as err:
        read_recording(path, allow_clipped=False)
    assert err.value.field == "adc_clipped_y1"


def test_writer_replaces_atomically_and_leaves_no_temp_file(tmp_path):
    path = write_recording(make_recording(), tmp_path / "x.csv")
    write_recording(make_recording(n=20), path)
    assert [p.name for p in tmp_path.iterdir()] == ["x.csv"]
    assert read_recording(path).n == 20
