"""Command-line inputs: recordings named by files or folders, read with a progress bar."""

from __future__ import annotations

from pathlib import Path

from host.cli.progress import progress
from host.errors import RecordingError
from host.recording import Recording, read_recording

__all__ = ["recording_paths", "read_recordings"]


def recording_paths(items) -> list[Path]:
    """Files as given, folders expanded to their *.csv files (sorted)."""
    paths = []
    for item in map(Path, items):
        if item.is_dir():
            found = sorted(item.glob("*.csv"))
            if not found:
                raise RecordingError(item, "folder holds no .csv recordings")
            paths += found
        elif item.exists():
            paths.append(item)
        else:
            raise RecordingError(item, "no such file or folder")
    return paths


def read_recordings(items, *, restart: int | None = None, quiet: bool = False) -> list[Recording]:
    """Read every recording; ``restart`` keeps only those whose metadata restart matches."""
    recs = []
    for path in progress(recording_paths(items), desc="read", unit="file", quiet=quiet):
        rec = read_recording(path)
        rec.metadata.setdefault("path", str(path))
        if restart is None or str(rec.metadata.get("restart")) == str(restart):
            recs.append(rec)
    if not recs:
        raise RecordingError(Path(items[0]), f"no recording with restart {restart}")
    return recs
