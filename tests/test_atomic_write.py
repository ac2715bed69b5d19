"""Recordings and tables are written whole, with the mode the umask gives (host.atomic_write)."""

import os
import stat

import numpy as np
import pytest

from host.atomic_write import write_atomic
from host.exporter import write_image
from host.recording import Recording, read_recording, write_recording


def _recording() -> Recording:
    t = np.arange(40) / 200.0
    return Recording(t0=0.0, fs=200.0, y1=np.sin(t), y2=np.cos(t),
                     keyphasor=np.array([0.0125, 0.0725, 0.1325]),
                     metadata={"condition": "normal"})


WRITERS = {
    "write_atomic": lambda path: write_atomic(path, b"\x00\x01bytes"),
    "write_image": lambda path: write_image(path, b"RFDI image bytes"),
    "write_recording": lambda path: write_recording(_recording(), path),
}


@pytest.fixture
def umask():
    """Set the process umask for one test, restore it after."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


@pytest.mark.parametrize("writer", sorted(WRITERS))
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_file_has_the_mode_the_umask_gives(tmp_path, umask, writer, mask, mode):
    umask(mask)
    path = tmp_path / "out.bin"
    WRITERS[writer](path)
    assert stat.S_IMODE(path.stat().st_mode) == mode
    # the same as a plain open() under this umask: the independent reference
    plain = tmp_path / "plain.bin"
    plain.write_bytes(b"")
    assert stat.S_IMODE(plain.stat().st_mode) == mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin", "plain.bin"]


def test_content_is_the_bytes_given_and_recordings_read_back(tmp_path):
    data = bytes(range(256)) * 3
    assert write_atomic(tmp_path / "a.bin", data).read_bytes() == data
    rec = _recording()
    back = read_recording(write_recording(rec, tmp_path / "r.csv"))
    assert np.array_equal(back.keyphasor, rec.keyphasor)
    assert np.allclose(back.y1, rec.y1, atol=5e-7)      # the file keeps 6 decimals of um


def test_failed_rename_leaves_no_file_and_no_temporary(tmp_path, monkeypatch):
    def refuse(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="No space"):
        write_image(tmp_path / "tables.rfdi", b"x" * 1000)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file_whole(tmp_path, monkeypatch):
    path = tmp_path / "rec.csv"
    path.write_bytes(b"old content")

    def fail(fd):
        raise OSError(5, "Input/output error")
    monkeypatch.setattr(os, "fsync", fail)              # the disk fails while flushing
    with pytest.raises(OSError, match="Input/output"):
        write_recording(_recording(), path)
    assert path.read_bytes() == b"old content"
    assert [p.name for p in tmp_path.iterdir()] == ["rec.csv"]
