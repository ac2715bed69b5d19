"""Importers for public rotor-fault data layouts (docs/recording-format.md "Importers").

* MaFaulDa CSV: no header, 8 columns at 50 kHz, column 1 the tachometer;
* CWRU .mat (``scipy.io.loadmat``): ``X###_DE_time`` accelerometer in g, ``X###RPM`` scalar;
* a generic CSV with a column mapping (probe displacements, optional tachometer).

Columns are counted from 1 everywhere (arguments, metadata, messages), as a spreadsheet does.
Each importer anti-alias filters and resamples to the acquisition rate (polyphase FIR,
:func:`decimate`), finds keyphasor pulse times on the tachometer waveform at the source rate
(:func:`detect_pulses`, the pulse train itself is never resampled), and returns a
:class:`host.recording.Recording`. Accelerometer channels are integrated twice to displacement
(:func:`accel_to_displacement`): that is absolute casing motion, not shaft motion, and the
metadata says so.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
from scipy import io, signal

from host.datasets import CWRU_LOAD_RPM, cwru_file, mafaulda_class
from host.errors import RecordingError
from host.recording import SYNTHESISED_KEYPHASOR, Recording

__all__ = ["decimate", "resample_recording", "detect_pulses", "accel_to_displacement",
           "read_numeric_csv", "import_mafaulda", "import_cwru", "import_generic_csv"]

G_M_S2 = 9.80665


def decimate(x: np.ndarray, fs_in: float, fs_out: float) -> np.ndarray:
    """Resample axis 0 from fs_in to fs_out (down or up) with a zero-phase Kaiser FIR filter.

    With f = min(fs_in, fs_out): pass band 0.4 f, >= 60 dB attenuation from 0.5 f (anti-alias
    going down, anti-image going up); rational ratio up/down; output sample k at k / fs_out.
    """
    ratio = Fraction(fs_out / fs_in).limit_denominator(100_000)
    up, down = ratio.numerator, ratio.denominator
    fs_up, f = fs_in * up, min(fs_in, fs_out)
    numtaps, beta = signal.kaiserord(60.0, 0.1 * f / (0.5 * fs_up))
    numtaps += 1 - numtaps % 2
    taps = signal.firwin(numtaps, 0.45 * f, window=("kaiser", beta), fs=fs_up)
    return signal.resample_poly(x, up, down, axis=0, window=taps)


def resample_recording(rec: Recording, fs: float) -> Recording:
    """``rec`` at ``fs`` Hz: probes through :func:`decimate`, keyphasor pulse times kept as
    they are (those outside the new samples' intervals dropped), metadata ``resampled_from_hz``
    added."""
    y = decimate(np.c_[rec.y1, rec.y2], rec.fs, fs)
    kp = rec.keyphasor
    inside = (kp > rec.t0 - 1.0 / fs) & (kp <= rec.t0 + (y.shape[0] - 1) / fs)
    meta = {**rec.metadata, "resampled_from_hz": f"{rec.fs:g}"}
    return Recording(t0=rec.t0, fs=fs, y1=y[:, 0], y2=y[:, 1], keyphasor=kp[inside],
                     metadata=meta)


def detect_pulses(tach: np.ndarray, fs: float, *, hysteresis: float = 0.1,
                  debounce: float = 0.5) -> np.ndarray:
    """Once-per-revolution pulse times (s) from a tachometer waveform.

    State levels are the medians of the lower and upper halves of the signal range; a rising
    edge is counted when the signal goes above mid + hysteresis*span after having been below
    mid - hysteresis*span; its time is the linear interpolation of the mid-level crossing.
    Events closer than ``debounce`` x the median period are dropped.
    """
    x = np.asarray(tach, dtype=float)
    lo_guess, hi_guess = np.percentile(x, [1, 99])
    mid0 = 0.5 * (lo_guess + hi_guess)
    low, high = np.median(x[x <= mid0]), np.median(x[x > mid0])
    span = high - low
    if not span > 0:
        return np.zeros(0)
    mid = 0.5 * (low + high)
    state = np.where(x > mid + hysteresis * span, 1, np.where(x < mid - hysteresis * span,
                                                               -1, 0))
    armed = np.flatnonzero(state)
    rises = armed[1:][(state[armed[1:]] == 1) & (state[armed[:-1]] == -1)]
    times = np.array([_crossing(x, i, mid) for i in rises]) / fs
    if times.size > 2:
        period = np.median(np.diff(times))
        keep = np.r_[True, np.diff(times) > debounce * period]
        times = times[keep]
    return times


def _crossing(x: np.ndarray, i: int, level: float) -> float:
    """Fractional sample index of the last upward crossing of ``level`` at or before i."""
    j = i
    while j > 0 and x[j - 1] >= level:
        j -= 1
    if j == 0:
        return 0.0
    return j - 1 + (level - x[j - 1]) / (x[j] - x[j - 1])


def accel_to_displacement(acc: np.ndarray, fs: float, f_hp: float) -> np.ndarray:
    """Double integration in the frequency domain, X = -A / (2 pi f)^2, zero below f_hp."""
    spec = np.fft.rfft(acc, axis=0)
    f = np.fft.rfftfreq(acc.shape[0], 1.0 / fs)
    gain = np.zeros_like(f)
    gain[f >= f_hp] = -1.0 / (2.0 * np.pi * f[f >= f_hp]) ** 2
    return np.fft.irfft(spec * gain.reshape(-1, *([1] * (acc.ndim - 1))), n=acc.shape[0],
                        axis=0)


def read_numeric_csv(path: str | Path, *, delimiter: str = ",", skip_rows: int = 0,
                     columns: int | None = None) -> np.ndarray:
    """Numeric table from a CSV; RecordingError naming the first bad line (1-based)."""
    path = Path(path)
    try:
        data = np.loadtxt(path, delimiter=delimiter, skiprows=skip_rows, ndmin=2)
    except OSError as exc:
        raise RecordingError(path, f"cannot read: {exc}") from None
    except ValueError:
        raise _first_bad_line(path, delimiter, skip_rows) from None
    if columns is not None and data.shape[1] < columns:
        raise RecordingError(path, f"{data.shape[1]} columns, expected {columns}",
                             line=skip_rows + 1)
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        raise RecordingError(path, "non-finite value", line=skip_rows + 1 + int(bad[0, 0]),
                             field=f"column {int(bad[0, 1]) + 1}")
    return data


def _first_bad_line(path: Path, delimiter: str, skip_rows: int) -> RecordingError:
    width = None
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            if lineno <= skip_rows or not line.strip():
                continue
            cells = line.strip().split(delimiter)
            width = width or len(cells)
            if len(cells) != width:
                return RecordingError(path, f"{len(cells)} fields, expected {width} "
                                            "(truncated row?)", line=lineno)
            for cell in cells:
                try:
                    float(cell)
                except ValueError:
                    return RecordingError(path, f"not a number: {cell[:20]!r}", line=lineno)
    return RecordingError(path, "unreadable numeric table")


def _recording(disp_m: np.ndarray, fs: float, pulses: np.ndarray, meta: dict) -> Recording:
    """Wrap displacements (m, n x 2, at fs) with the pulses inside the span, one per row."""
    y = disp_m * 1e6
    n = y.shape[0]
    pulses = pulses[(pulses > -1.0 / fs) & (pulses <= (n - 1) / fs)]
    keep = np.r_[True, np.diff(np.ceil(pulses * fs - 1e-6)) > 0] if pulses.size else []
    return Recording(t0=0.0, fs=fs, y1=y[:, 0], y2=y[:, 1], keyphasor=pulses[keep],
                     metadata=meta)


def import_mafaulda(path: str | Path, *, fs: float = 200.0, fs_in: float = 50_000.0,
                    channels: tuple[int, int] = (3, 4), volts_per_g: float = 0.1,
                    f_hp: float = 5.0) -> Recording:
    """MaFaulDa CSV: tach in column 1, accelerometers (V, ``volts_per_g``) as y1, y2.

    Default channels are the underhang radial and tangential accelerometers (columns 3, 4).
    The condition is the data set's class from its folders (host.datasets.mafaulda_class, with
    ``bearing`` underhang / overhang for a bearing fault); none is written for another folder.
    """
    path = Path(path)
    data = read_numeric_csv(path, columns=8)
    pulses = detect_pulses(data[:, 0], fs_in)
    acc = data[:, [c - 1 for c in channels]] / volts_per_g * G_M_S2
    acc_ds = decimate(acc, fs_in, fs)
    disp = accel_to_displacement(acc_ds, fs, f_hp)
    meta = {"source": f"MaFaulDa {path.name}", "condition": None,
            "channels": f"y1, y2 = columns {channels[0]}, {channels[1]}: casing "
                        "acceleration integrated to displacement (not shaft motion)",
            "nominal_speed_hz": path.stem, "highpass_hz": f"{f_hp:g}"}
    found = mafaulda_class(path)
    if found is None:
        del meta["condition"]
    else:
        meta["condition"] = found[0]
        if found[1]:
            meta["bearing"] = found[1]
    return _recording(disp, fs, pulses, meta)


def import_cwru(path: str | Path, *, fs: float = 200.0, fs_in: float = 12_000.0,
                rpm: float | None = None, f_hp: float = 5.0) -> Recording:
    """CWRU .mat: drive-end (y1) and fan-end (y2, or DE again) accelerometers in g.

    The file's number (its variables' ``X###``; with several, the one the file name starts
    with) gives the condition, fault diameter and load by the Data Center's 12 kHz drive-end
    numbering (host.datasets); a number outside it gets no condition.  There is no tachometer:
    the keyphasor is synthesised from the RPM scalar with an arbitrary zero angle, and the
    metadata ``keyphasor`` says so (training leaves the phase features out, host.train).
    """
    path = Path(path)
    try:
        mat = io.loadmat(path)
    except (OSError, ValueError, NotImplementedError) as exc:
        raise RecordingError(path, f"not a readable .mat file: {exc}") from None
    number = _cwru_number(mat, path)
    de = _mat_key(mat, rf"X{number}_DE_time$", path)
    fe = next((k for k in mat if re.search(rf"X{number}_FE_time$", k)), de)
    if rpm is None:
        key = next((k for k in mat if re.search(rf"X{number}RPM$", k)), None)
        if key is None:
            raise RecordingError(path, f"no RPM scalar X{number}RPM in the file; pass rpm= "
                                       "(import --rpm)", field="RPM")
        rpm = float(np.ravel(mat[key])[0])
    acc = np.c_[np.ravel(mat[de]), np.ravel(mat[fe])] * G_M_S2
    if not np.all(np.isfinite(acc)):
        raise RecordingError(path, "non-finite sample", field=de)
    disp = accel_to_displacement(decimate(acc, fs_in, fs), fs, f_hp)
    period = 60.0 / rpm
    pulses = np.arange(0.0, disp.shape[0] / fs, period)
    meta = {"source": f"CWRU {path.name}", "channels": f"y1={de}, y2={fe}: casing "
            "acceleration integrated to displacement", "speed_rpm": f"{rpm:g}",
            "keyphasor": f"{SYNTHESISED_KEYPHASOR} from RPM, arbitrary zero: 1X phase "
                         "meaningless", "highpass_hz": f"{f_hp:g}",
            **_cwru_class(int(number))}
    return _recording(disp, fs, pulses, meta)


def _cwru_number(mat: dict, path: Path) -> str:
    """The X### number of the file's drive-end variable (the file name's, if it has several)."""
    found = [m.group(1) for k in mat if (m := re.search(r"X(\d+)_DE_time$", k))]
    if not found:
        raise RecordingError(path, "no drive-end variable X###_DE_time", field="X###_DE_time")
    lead = re.match(r"\d+", path.stem)
    named = [n for n in found if lead and int(n) == int(lead.group())]
    return (named or found)[0]


def _cwru_class(number: int) -> dict:
    """Metadata of a file number in the 12 kHz drive-end numbering (none outside it)."""
    got = cwru_file(number)
    if got is None:
        return {"cwru_file": str(number)}
    meta = {"condition": got.condition, "cwru_file": str(number), "load_hp": str(got.load_hp),
            "nominal_rpm": str(CWRU_LOAD_RPM[got.load_hp])}
    if got.diameter_in:
        meta["fault_diameter_in"] = f"{got.diameter_in:g}"
    if got.position:
        meta["outer_race_position"] = got.position
    return meta


def _mat_key(mat: dict, pattern: str, path: Path) -> str:
    for key in mat:
        if re.search(pattern, key):
            return key
    raise RecordingError(path, f"no variable matching {pattern!r}", field=pattern)


def import_generic_csv(path: str | Path, *, fs_in: float, mapping: dict, fs: float = 200.0,
                       scale_to_um: float = 1.0, delimiter: str = ",",
                       skip_rows: int = 0) -> Recording:
    """Generic probe CSV: ``mapping`` gives the columns (counted from 1) of ``y1``, ``y2`` and
    optional ``tach``; ``scale_to_um`` converts the file's units to micrometres."""
    path = Path(path)
    for key in ("y1", "y2"):
        if key not in mapping:
            raise RecordingError(path, "column mapping needs y1 and y2", field=key)
    if min(mapping.values()) < 1:
        raise RecordingError(path, "columns are counted from 1", field="mapping")
    data = read_numeric_csv(path, delimiter=delimiter, skip_rows=skip_rows,
                            columns=max(mapping.values()))
    col = {k: data[:, v - 1] for k, v in mapping.items()}
    pulses = detect_pulses(col["tach"], fs_in) if "tach" in col else np.zeros(0)
    disp = np.c_[col["y1"], col["y2"]] * scale_to_um * 1e-6
    meta = {"source": f"generic CSV {path.name}",
            "channels": ", ".join(f"{k}=column {v}" for k, v in mapping.items()),
            "source_rate_hz": f"{fs_in:g}"}
    if not math.isclose(fs_in, fs):
        disp = decimate(disp, fs_in, fs)
    return _recording(disp, fs, pulses, meta)
