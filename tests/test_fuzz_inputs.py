"""Fuzzing the recording reader: random bytes and random damage to a valid file.

Whatever the bytes, ``read_recording`` either returns a Recording or raises RecordingError
(the CLI's one-line error naming file and line); nothing else may escape.  A result that is
returned must be self-consistent: finite samples, increasing pulse times.  The tables loader's
fuzz tests are in tests/test_loader.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from host.errors import RecordingError
from host.recording import read_recording

GOOD = (Path(__file__).parent / "data" / "bad" / "good.csv").read_bytes()
HEAD, _, BODY = GOOD.partition(b"t_s,")
SHORT = HEAD + b"t_s," + b"\n".join(BODY.split(b"\n")[:41]) + b"\n"     # 40 data rows
FUZZ = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def _read(tmp_path, data: bytes, **kw):
    path = tmp_path / "fuzz.csv"
    path.write_bytes(data)
    try:
        rec = read_recording(path, **kw)
    except RecordingError as exc:
        assert exc.path == str(path) and "\n" not in str(exc)
        return None
    assert np.all(np.isfinite(rec.y1)) and np.all(np.isfinite(rec.y2))
    assert np.all(np.diff(rec.keyphasor) > 0) and rec.fs > 0
    return rec


@FUZZ
@given(data=st.binary(max_size=400))
def test_random_bytes(tmp_path, data):
    _read(tmp_path, data)


@FUZZ
@given(data=st.binary(max_size=300))
def test_random_bytes_after_a_valid_header(tmp_path, data):
    _read(tmp_path, HEAD + data)


_TOKENS = st.sampled_from([b",", b"\n", b"\r", b"#", b":", b"-", b".", b"e", b"9", b"0", b"1",
                           b"nan", b"inf", b"1e999", b" ", b"\xff", b"\x00", b"\xc3\xa9"])


@st.composite
def _mutated(draw):
    """SHORT with 1-4 edits: delete, insert, replace, duplicate or drop a line, truncate."""
    data = bytearray(SHORT)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "replace", "dup", "drop", "cut"]))
        at = draw(st.integers(0, len(data)))
        if kind == "delete":
            del data[at:at + draw(st.integers(1, 8))]
        elif kind == "insert":
            data[at:at] = draw(_TOKENS)
        elif kind == "replace" and at < len(data):
            data[at] = draw(st.integers(0, 255))
        elif kind in ("dup", "drop"):
            lines = bytes(data).split(b"\n")
            k = at % len(lines)
            lines[k:k + 1] = [lines[k]] * (2 if kind == "dup" else 0)
            data = bytearray(b"\n".join(lines))
        elif kind == "cut":
            del data[at:]
    return bytes(data)


@FUZZ
@given(data=_mutated(), strict=st.booleans())
def test_mutations_of_a_valid_file(tmp_path, data, strict):
    _read(tmp_path, data, allow_clipped=not strict)


@FUZZ
@given(key=st.sampled_from(["sample_rate_hz", "t0_s", "displacement_unit", "adc_clipped_y1",
                            "rotorfdi-recording"]),
       value=st.text(max_size=12) | st.sampled_from(["1e308", "-0", "1e-320", "nan", "200",
                                                     "µm", "mm", "-1", "3", "1_0"]))
def test_header_values(tmp_path, key, value):
    lines = SHORT.decode("utf-8").split("\n")
    lines = [f"# {key}: {value}" if line.startswith(f"# {key}:") else line for line in lines]
    if "\n" in value or "\r" in value:
        return
    _read(tmp_path, "\n".join(lines).encode("utf-8", "surrogatepass"), allow_clipped=False)


def test_the_unmutated_file_reads(tmp_path):
    rec = _read(tmp_path, SHORT)
    assert rec is not None and rec.n == 40 and rec.keyphasor.size > 0
