"""One recording of a fleet replay: the task a Dask worker runs (``rotorfdi fleet``).

The recording is read in chunks (host.recording.read_chunks) and streamed through the firmware
model (``Target.stream``, what ``firmware_model.target.run`` wraps), so a worker holds one chunk
of one recording at a time.  Each window goes to the recording's JSON-lines log as it ends,
through the same code as ``rotorfdi run --out`` (host.replay ``Log``/``Windows``: written to
``.part``, renamed when whole).  The task returns the recording's summary row; a failure (bad
file, bad rate, anything else) is a row with its error, never an exception.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Job", "replay", "log_names", "digest", "rss_mb"]

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


@dataclass(frozen=True)
class Job:
    """One replay: the recording as named, where its log goes, the tables image and the card
    (firmware_model.target.TargetConfig), samples per chunk."""

    recording: str
    log: str
    tables: bytes
    config: object
    chunk: int


def digest(image: bytes) -> str:
    """Short SHA-256 of a tables image (a resumed row counts only for the same tables)."""
    return hashlib.sha256(image).hexdigest()[:16]


def log_names(paths) -> list[str]:
    """A log file name per recording: its stem, with a hash of the whole path where two stems
    collide (deterministic, so ``--resume`` finds the same names)."""
    stems = [Path(p).stem for p in paths]
    seen = {s: stems.count(s) for s in stems}
    return [f"{s}.jsonl" if seen[s] == 1 else
            f"{s}-{hashlib.sha256(str(p).encode()).hexdigest()[:8]}.jsonl"
            for s, p in zip(stems, paths)]


def rss_mb() -> float:
    """This process's resident set size, MB (/proc/self/statm; 0 where there is none), taken
    after each chunk (``rss_peak_mb``)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * _PAGE / 1e6
    except OSError:
        return 0.0


def replay(job: Job) -> dict:
    """The task: the recording's summary row, ``status`` 'ok' or 'error' (with ``error``)."""
    start = time.perf_counter()
    try:
        row = _replay(job)
    except Exception as exc:                      # noqa: BLE001 -- reported, the fleet goes on
        text = str(exc) if isinstance(exc, (OSError, ValueError)) \
            else f"{type(exc).__name__}: {exc}"
        row = {"recording": job.recording, "status": "error", "error": text}
    row["wall_s"] = round(time.perf_counter() - start, 3)
    return row


def _replay(job: Job) -> dict:
    from types import SimpleNamespace

    import numpy as np

    from firmware_model.target import Target
    from host.recording import read_chunks
    from host.replay import Log, Windows, input_flags
    from host.report import verdict

    rss = [rss_mb()]
    target = Target(job.config)
    status = target.boot(job.tables)
    if not status.loaded:
        raise ValueError(status.reason)
    tables = status.tables
    chunks = read_chunks(job.recording, job.chunk)
    first = next(chunks)
    windows = Windows([first], [job.recording], tables.network.labels, tables.config.window)
    span = tables.config.window / first.fs

    pulses, samples = [], [0]           # every chunk's pulse times and rows: the input flags

    def fed():
        """The chunks, each one's pulses (and the last window's before it) given to Windows,
        which reads them when the chunk's windows come out."""
        chunk, tail = first, np.empty(0)
        while chunk is not None:
            chunk.metadata["path"] = job.recording        # the rate error names the file
            pulses.append(chunk.keyphasor)
            samples[0] += chunk.n
            windows.pulses[0] = np.concatenate([tail, chunk.keyphasor])
            yield chunk
            rss.append(rss_mb())
            end = chunk.t0 + chunk.n / chunk.fs
            tail = windows.pulses[0][windows.pulses[0] > end - span]
            chunk = next(chunks, None)

    log = Log(Path(job.log), windows)
    seen = []
    try:
        for rec in target.stream(fed(), name=job.recording):
            log.write(rec)
            d = windows.record(rec)
            seen.append({"class": d["class"], "alarm": d["alarm"], "t": d["t"]})
    except BaseException:
        log.close(whole=False)
        raise
    log.close(whole=True)
    trace = target.last_trace
    v = verdict(job.recording, seen, windows.classes).as_dict()
    whole = SimpleNamespace(metadata=first.metadata, keyphasor=np.concatenate(pulses),
                            t0=first.t0, n=samples[0], fs=first.fs)
    return {"recording": job.recording, "status": "ok", "log": Path(job.log).name,
            "tables": digest(job.tables), "format": trace.fmt,
            "verdict": v["majority"], "share": v["share"], "windows": v["windows"],
            "decided": v["decided"], "undecided": v["undecided"], "counts": v["counts"],
            "alarms": v["alarms"], "first_alarm_s": v["first_alarm_s"],
            "worst_cycles": trace.isr.max, "budget_cycles": trace.isr.budget,
            "overruns": trace.isr.overruns, "events": dict(trace.events),
            "input_flags": input_flags(whole, job.recording, tables.config,
                                       job.config.settle_s),
            "samples": trace.samples, "seconds": trace.samples / first.fs,
            "rss_start_mb": round(rss[0], 1), "rss_first_chunk_mb": round(rss[1], 1),
            "rss_peak_mb": round(max(rss), 1), "worker_peak_mb": round(_peak_mb(), 1)}


def _peak_mb() -> float:
    """The worker's peak RSS over its life so far, MB (VmHWM of /proc/self/status: unlike
    ru_maxrss it starts afresh at exec, not at the parent's peak; 0 where there is none)."""
    try:
        with open("/proc/self/status") as fh:
            kb = next(line.split()[1] for line in fh if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return 0.0
    return int(kb) * 1024 / 1e6
