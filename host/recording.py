"""Recording files: CSV with a ``# key: value`` metadata header (docs/recording-format.md).

A recording holds two probe displacements y1 (horizontal) and y2 (vertical) in micrometres,
sampled at ``fs`` from ``t0``, and the keyphasor pulse times in seconds on the same time base.
In the file each pulse is stored on the row of the sample interval (t_{k-1}, t_k] it falls in:
``kp`` = 1 and ``kp_t_s`` = its exact time, so a firmware model can latch sub-sample times.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_model.timer import TIME_DECIMALS, pulse_rows
from host.atomic_write import write_atomic
from host.errors import RecordingError

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "COLUMNS", "Recording", "read_recording",
           "read_chunks", "write_recording", "pulse_rows", "span", "SYNTHESISED_KEYPHASOR",
           "keyphasor_synthesised"]

FORMAT_NAME = "rotorfdi-recording"
FORMAT_VERSION = 1
COLUMNS = ("t_s", "y1_um", "y2_um", "kp", "kp_t_s")
_UNITS = {"um": 1.0, "µm": 1.0, "mm": 1000.0}
_RESERVED = ("sample_rate_hz", "t0_s", "displacement_unit")
SYNTHESISED_KEYPHASOR = "synthesised"
"""How the metadata ``keyphasor`` starts when the pulses were made from a nominal speed, not
measured (CWRU has no tachometer): the 1X phase means nothing."""


@dataclass
class Recording:
    """Probe signals y1, y2 (um) at ``fs`` Hz from ``t0`` s, keyphasor pulse times (s)."""

    t0: float
    fs: float
    y1: np.ndarray
    y2: np.ndarray
    keyphasor: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        self.y1 = np.asarray(self.y1, dtype=float)
        self.y2 = np.asarray(self.y2, dtype=float)
        self.keyphasor = np.asarray(self.keyphasor, dtype=float)
        if self.y1.shape != self.y2.shape or self.y1.ndim != 1:
            raise ValueError("y1 and y2 must be 1-D arrays of equal length")
        if not self.fs > 0:
            raise ValueError("fs must be positive")
        if np.any(np.diff(self.keyphasor) <= 0):
            raise ValueError("keyphasor pulse times must be strictly increasing")

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.y1.shape[0]

    @property
    def t(self) -> np.ndarray:
        """Sample times t0 + k / fs (s)."""
        return self.t0 + np.arange(self.n) / self.fs


def keyphasor_synthesised(rec: Recording) -> bool:
    """Whether the recording's keyphasor pulses were synthesised, not measured (its metadata
    ``keyphasor`` starts with :data:`SYNTHESISED_KEYPHASOR`)."""
    return str(rec.metadata.get("keyphasor", "")).startswith(SYNTHESISED_KEYPHASOR)


def span(rec: Recording, start: int, stop: int) -> Recording:
    """Samples [start, stop) of a recording, its time base kept (t0 moves to the first kept
    sample) with the keyphasor pulses of those samples' intervals; metadata copied."""
    start, stop = max(0, start), min(rec.n, stop)
    rows = pulse_rows(rec.keyphasor, rec.t0, rec.fs)
    keep = (rows >= start) & (rows < stop)
    return Recording(rec.t0 + start / rec.fs, rec.fs, rec.y1[start:stop], rec.y2[start:stop],
                     rec.keyphasor[keep], dict(rec.metadata))


def write_recording(rec: Recording, path: str | Path) -> Path:
    """Write ``rec`` to ``path`` whole (host.atomic_write: mode as the umask gives)."""
    path = Path(path)
    rows = pulse_rows(rec.keyphasor, rec.t0, rec.fs)
    if rows.size and (rows[0] < 0 or rows[-1] >= rec.n):
        raise RecordingError(path, "keyphasor pulse outside the recorded time span")
    if np.any(np.diff(rows) == 0):
        raise RecordingError(path, "two keyphasor pulses in one sample interval "
                                   "(speed above the sample rate)")
    text = _header(rec, path) + _body(rec, rows)
    return write_atomic(path, text.encode("utf-8"))


def _header(rec: Recording, path: Path) -> str:
    lines = [f"# {FORMAT_NAME}: {FORMAT_VERSION}", f"# sample_rate_hz: {rec.fs!r}",
             f"# t0_s: {rec.t0!r}", "# displacement_unit: um"]
    for key, value in rec.metadata.items():
        text = str(value)
        if key in _RESERVED or key == FORMAT_NAME or not key.isidentifier() \
                or "\n" in text or "\r" in text:
            raise RecordingError(path, f"metadata key {key!r} or its value cannot be written",
                                 field=key)
        lines.append(f"# {key}: {text}")
    lines.append(",".join(COLUMNS))
    return "\n".join(lines) + "\n"


def _body(rec: Recording, rows: np.ndarray) -> str:
    kp_t = [""] * rec.n
    kp = ["0"] * rec.n
    for k, tp in zip(rows.tolist(), np.round(rec.keyphasor, TIME_DECIMALS).tolist()):
        kp_t[k] = f"{tp:.{TIME_DECIMALS}f}"
        kp[k] = "1"
    t = np.round(rec.t, TIME_DECIMALS).tolist()
    return "".join(f"{a:.9f},{b:.6f},{c:.6f},{d},{e}\n"
                   for a, b, c, d, e in zip(t, rec.y1.tolist(), rec.y2.tolist(), kp, kp_t))


def read_recording(path: str | Path, *, allow_clipped: bool = True) -> Recording:
    """Read and validate a recording; raises RecordingError naming file and line.

    Checks: format line and version, required header keys, units, column names, row length,
    numbers finite, time stamps on the declared grid (rate and gaps), keyphasor flags, times
    inside their sample interval and strictly increasing. With ``allow_clipped=False`` a
    recording whose header declares clipped ADC samples is rejected too.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RecordingError(path, f"cannot read: {exc}") from None
    lines = _lines(raw, path)
    meta, start = _parse_header(lines, path)
    fs, t0, scale = _header_numbers(meta, path)
    cols = _columns(lines, start, path)
    data = _parse_rows(lines, start + 1, cols, fs, t0, path)
    rec = Recording(t0=t0, fs=fs, y1=data[0] * scale, y2=data[1] * scale,
                    keyphasor=data[2], metadata={k: v for k, v in meta.items()
                                                 if k not in _RESERVED})
    if not allow_clipped:
        for key in ("adc_clipped_y1", "adc_clipped_y2"):
            count = meta.get(key, "0") or "0"
            if not (count.isascii() and count.isdigit()):
                raise RecordingError(path, f"{count[:20]!r} is not a sample count", field=key)
            if int(count) > 0:
                raise RecordingError(path, "recording has clipped ADC samples", field=key)
    return rec


def read_chunks(path: str | Path, samples: int) -> Iterator[Recording]:
    """The recording as consecutive Recordings of ``samples`` rows (the last may be shorter),
    each on the file's time base, checked as read_recording checks (errors name the file's
    line); only one chunk's lines are held at a time."""
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise RecordingError(path, f"cannot read: {exc}") from None
    with fh:
        head = []
        while not head or head[-1].startswith(b"#"):
            line = fh.readline()
            head.append(line)
            if not line:
                break
        lines = _lines(b"".join(head), path)
        meta, start = _parse_header(lines, path)
        fs, t0, scale = _header_numbers(meta, path)
        cols = _columns(lines, start, path)
        metadata = {k: v for k, v in meta.items() if k not in _RESERVED}
        k0, before = 0, None
        while True:
            raw = b"".join(fh.readline() for _ in range(samples))
            if not raw and k0:
                return
            data = _parse_rows(_lines(raw, path, skip=start + 1 + k0), 0, cols, fs, t0, path,
                               k0=k0, skip=start + 1 + k0, before=before)
            n = data[0].size
            before = data[2][-1] if data[2].size else before
            yield Recording(t0=t0 + k0 / fs, fs=fs, y1=data[0] * scale, y2=data[1] * scale,
                            keyphasor=data[2], metadata=dict(metadata))
            k0 += n


def _lines(raw: bytes, path: Path, *, skip: int = 0) -> list[str]:
    """``raw`` decoded and split as text mode does (``skip``: file lines before it)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RecordingError(path, f"not UTF-8 text (byte 0x{raw[exc.start]:02x})",
                             line=skip + raw.count(b"\n", 0, exc.start) + 1) from None
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _parse_header(lines: list[str], path: Path) -> tuple[dict, int]:
    if not lines or lines[0].strip() != f"# {FORMAT_NAME}: {FORMAT_VERSION}":
        found = lines[0].strip()[:60] if lines else ""
        raise RecordingError(path, f"not a {FORMAT_NAME} version {FORMAT_VERSION} file "
                                   f"(first line {found!r})", line=1)
    meta = {}
    i = 1
    while i < len(lines) and lines[i].startswith("#"):
        key, sep, value = lines[i][1:].partition(":")
        if not sep or not key.strip():
            raise RecordingError(path, "header line must be '# key: value'", line=i + 1)
        meta[key.strip()] = value.strip()
        i += 1
    for key in _RESERVED:
        if key not in meta:
            raise RecordingError(path, "required header key missing", field=key)
    return meta, i


def _header_numbers(meta: dict, path: Path) -> tuple[float, float, float]:
    unit = meta["displacement_unit"]
    if unit not in _UNITS:
        raise RecordingError(path, f"unknown displacement unit {unit!r} (use um)",
                             field="displacement_unit")
    try:
        fs, t0 = float(meta["sample_rate_hz"]), float(meta["t0_s"])
    except ValueError:
        raise RecordingError(path, "sample_rate_hz and t0_s must be numbers",
                             field="sample_rate_hz") from None
    if not (math.isfinite(fs) and fs > 0 and math.isfinite(t0)):
        raise RecordingError(path, "sample_rate_hz must be positive, t0_s finite",
                             field="sample_rate_hz")
    return fs, t0, _UNITS[unit]


def _columns(lines: list[str], i: int, path: Path) -> list[int]:
    if i >= len(lines) or not lines[i].strip():
        raise RecordingError(path, "column header row missing", line=i + 1)
    names = [c.strip() for c in lines[i].split(",")]
    for col in COLUMNS:
        if col not in names:
            raise RecordingError(path, f"missing column {col!r}", line=i + 1, field=col)
    return [names.index(col) for col in COLUMNS]


def _parse_rows(lines, first, cols, fs, t0, path, *, k0=0, skip=0, before=None):
    """Parse and validate the data rows; returns (y1, y2, pulse times).  A chunk: its rows
    are samples ``k0``... of the file, ``skip`` file lines come before ``lines``, ``before``
    is the last pulse time before it."""
    ended = bool(lines) and lines[-1] == ""
    if ended:
        lines = lines[:-1]
    n = len(lines) - first
    if n <= 0:
        raise RecordingError(path, "no data rows", line=skip + first + 1)
    if not ended:       # a cut inside the last field can still parse: refuse it
        raise RecordingError(path, "last row has no line end (truncated file)",
                             line=skip + len(lines))
    y = np.empty((2, n))
    pulses = [] if before is None else [before]
    width = max(cols) + 1
    tol = min(1e-6, 0.01 / fs)
    for k in range(n):
        lineno = skip + first + k + 1
        cells = lines[first + k].split(",")
        if len(cells) < width:
            raise RecordingError(path, f"truncated row: {len(cells)} of {width} fields",
                                 line=lineno)
        t, y[0, k], y[1, k] = (_number(cells[c], COLUMNS[j], path, lineno)
                               for j, c in enumerate(cols[:3]))
        _check_time(t, k0 + k, t0, fs, tol, path, lineno)
        flag, kp_t = cells[cols[3]].strip(), cells[cols[4]].strip()
        if flag not in ("0", "1") or (flag == "1") != bool(kp_t):
            raise RecordingError(path, "kp must be 1 with a kp_t_s time, or 0 with none",
                                 line=lineno, field="kp")
        if kp_t:
            pulses.append(_pulse(kp_t, t, fs, tol, pulses, path, lineno))
    return y[0], y[1], np.array(pulses[0 if before is None else 1:])


def _number(text: str, name: str, path: Path, lineno: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RecordingError(path, f"not a number: {text.strip()[:20]!r}", line=lineno,
                             field=name) from None
    if not math.isfinite(value):
        raise RecordingError(path, f"non-finite value {text.strip()!r}", line=lineno,
                             field=name)
    return value


def _check_time(t, k, t0, fs, tol, path, lineno):
    expected = t0 + k / fs
    if abs(t - expected) <= tol:
        return
    if k == 1:
        raise RecordingError(path, f"sample interval {t - t0:.9g} s does not match "
                                   f"sample_rate_hz {fs:g} (wrong rate)", line=lineno,
                             field="t_s")
    raise RecordingError(path, f"time {t:.9f} s, expected {expected:.9f} s (gap or "
                               "irregular sampling)", line=lineno, field="t_s")


def _pulse(text, t, fs, tol, pulses, path, lineno):
    tp = _number(text, "kp_t_s", path, lineno)
    if pulses and tp <= pulses[-1]:
        raise RecordingError(path, f"keyphasor time {tp:.9f} s not after the previous "
                                   f"pulse {pulses[-1]:.9f} s (non-monotonic)", line=lineno,
                             field="kp_t_s")
    if not (t - 1.0 / fs - tol < tp <= t + tol):
        raise RecordingError(path, f"keyphasor time {tp:.9f} s outside its sample interval "
                                   f"({t - 1.0 / fs:.9f}, {t:.9f}]", line=lineno,
                             field="kp_t_s")
    return tp
