"""Long runs: does the firmware model's memory grow with the length of the recording?

    python -m benchmarks.longrun [--json] [--minutes 1,5,10] [--whole 1,3]

The signal is generated streaming: consecutive 60 s ``host.sim.simulate`` segments of the rotor
kit (normal condition) shifted onto one continuous time base, each with its own seed, so no
more than one segment is ever held.  (Segments are independent simulations: at each boundary
the rotor phase jumps, which the keyphasor sees as one irregular revolution per minute.)

Two measurements, float64 firmware, the CT tables of tests/data/bad/good_tables.bin (window 32):

* **streaming**: the firmware's sample ISR (``Firmware.sample``, the inner loop of
  ``Target.run``) fed segment by segment, each diagnosis counted and dropped, as a host that
  writes the log and forgets it.  Resident set size (``/proc/self/statm``) and peak RSS
  (``resource.getrusage``) are taken at each checkpoint of signal time.  ``Target.run`` itself
  cannot stream: it takes whole recordings (it stacks every channel into (n, streams) arrays,
  converts them all to ADC codes and pulse latches up front, and keeps every DiagnosisRecord
  in ``RunTrace.windows``), so
* **whole**: ``Target.run`` on one in-memory recording of each length, in a forked child per
  length: the bytes it holds per sample (the recording and the staged inputs, counted with
  ``nbytes``) and per window record (``sys.getsizeof`` of the record and its contents), and
  RSS / peak RSS before and after the run (the simulator's own peak comes before the run).

Samples/s are the counting path's (one Python call per primitive); the 24 h figures are
extrapolations from the measured slopes, labelled as such.
"""

from __future__ import annotations

import argparse
import json as jsonlib
import multiprocessing
import os
import platform
import resource
import sys
import time
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from firmware_model.target import Target, TargetConfig, _Run
from host.recording import Recording
from host.sim import simulate

__all__ = ["signal_chunks", "measure", "main"]

TABLES = Path(__file__).resolve().parent.parent / "tests" / "data" / "bad" / "good_tables.bin"
SEGMENT_S = 60.0
DAY_S = 86_400.0
_PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """Current resident set size, MB."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * _PAGE / 1e6


def peak_mb() -> float:
    """Peak resident set size of this process so far, MB (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6


def signal_chunks(seconds: float, *, segment_s: float = SEGMENT_S, seed: int = 0):
    """Yield Recordings of at most ``segment_s`` s, back to back on one time base."""
    t0, k = 0.0, 0
    while t0 < seconds - 1e-9:
        length = min(segment_s, seconds - t0)
        seg = simulate("rotor-kit", "normal", seconds=length, seed=seed + k)
        yield replace(seg, t0=t0, keyphasor=seg.keyphasor + t0)
        t0 += seg.n / seg.fs
        k += 1


def _target(fmt: str) -> Target:
    target = Target(TargetConfig(fmt=fmt, settle_s=2.0))
    status = target.boot(TABLES.read_bytes(), path=str(TABLES))
    if not status.loaded:
        raise RuntimeError(status.reason)
    return target


def streaming(checkpoints_min, fmt: str = "float64") -> list[dict]:
    """RSS at each checkpoint (minutes of signal) of one streamed replay."""
    target = _target(fmt)
    marks = sorted(float(m) * 60.0 for m in checkpoints_min)
    chunks = signal_chunks(marks[-1])
    first = next(chunks)
    run = _Run(target, target.tables.config, [first], ("stream",), None, None)
    fw = run._firmware(1)
    due = [int(round(m * first.fs)) for m in marks]
    rows, done, windows, start = [], 0, 0, time.perf_counter()
    chunk = first
    while chunk is not None:
        y1, y2, pulse, timing = run._inputs([chunk])
        for k in range(y1.shape[0]):
            _, out = fw.sample(y1[k], y2[k], pulse[k], timing[k])
            windows += out is not None
            done += 1
            if due and done >= due[0]:
                wall = time.perf_counter() - start
                rows.append({"signal_min": due.pop(0) / first.fs / 60.0, "samples": done,
                             "windows": windows, "rss_mb": round(rss_mb(), 1),
                             "peak_rss_mb": round(peak_mb(), 1), "wall_s": round(wall, 1),
                             "samples_per_s": round(done / wall, 1)})
        chunk = next(chunks, None)
    rows[-1]["events"] = {k: v for k, v in run.events.items() if v}
    return rows


def _whole_child(minutes: float, fmt: str, queue) -> None:
    parts = list(signal_chunks(minutes * 60.0))
    rec = Recording(0.0, parts[0].fs, np.concatenate([p.y1 for p in parts]),
                    np.concatenate([p.y2 for p in parts]),
                    np.concatenate([p.keyphasor for p in parts]), dict(parts[0].metadata))
    del parts
    target = _target(fmt)
    staged = _Run(target, target.tables.config, [rec], ("whole",), None, None)._inputs([rec])
    held = rec.y1.nbytes + rec.y2.nbytes + sum(a.nbytes for a in staged)
    del staged
    before, peak_before = rss_mb(), peak_mb()
    start = time.perf_counter()
    trace = target.run([rec])
    wall = time.perf_counter() - start
    queue.put({"signal_min": minutes, "samples": rec.n, "windows": len(trace.windows),
               "input_bytes_per_sample": round(held / rec.n, 1),
               "record_bytes": _deep_size(trace.windows[-1]),
               "rss_before_run_mb": round(before, 1), "rss_after_run_mb": round(rss_mb(), 1),
               "peak_before_run_mb": round(peak_before, 1),
               "peak_after_run_mb": round(peak_mb(), 1),
               "wall_s": round(wall, 1), "samples_per_s": round(rec.n / wall, 1)})


def _deep_size(record) -> int:
    """Bytes of a DiagnosisRecord with its tuples and numbers (the label string is shared)."""
    size = sys.getsizeof(record) + sys.getsizeof(getattr(record, "__dict__", {}))
    for f in fields(record):
        v = getattr(record, f.name)
        if isinstance(v, str):
            continue
        size += sys.getsizeof(v)
        if isinstance(v, tuple):
            size += sum(sys.getsizeof(x) for x in v)
    return size


def whole(lengths_min, fmt: str = "float64") -> list[dict]:
    """Target.run on whole in-memory recordings, one forked child per length."""
    ctx = multiprocessing.get_context("fork")
    rows = []
    for minutes in lengths_min:
        queue = ctx.Queue()
        child = ctx.Process(target=_whole_child, args=(float(minutes), fmt, queue))
        child.start()
        rows.append(queue.get())
        child.join()
    return rows


def _slope_mb_per_h(rows, key: str) -> float:
    a, b = rows[0], rows[-1]
    return (b[key] - a[key]) / ((b["signal_min"] - a["signal_min"]) / 60.0)


def measure(minutes=(1, 5, 10), whole_min=(1, 3), fmt: str = "float64") -> dict:
    """Both measurements and their honest extrapolations to 24 h of 200 Hz signal."""
    stream = streaming(minutes, fmt) if minutes else []
    runs = whole(whole_min, fmt) if whole_min else []
    out = {"machine": {"python": platform.python_version(), "cpu": platform.processor()
                       or platform.machine(), "cpus": os.cpu_count(),
                       "system": platform.platform()},
           "format": fmt, "streaming": stream, "whole": runs}
    warm = stream[1:] if len(stream) > 2 else stream
    slope = _slope_mb_per_h(warm, "rss_mb") if len(warm) > 1 else None
    rate = (stream or runs)[-1]["samples_per_s"]
    out["extrapolated_24h"] = {
        "streaming_rss_slope_mb_per_h": None if slope is None else round(slope, 2),
        "streaming_rss_mb": None if slope is None else round(
            stream[-1]["rss_mb"] + slope * (24.0 - stream[-1]["signal_min"] / 60.0), 1),
        "counting_path_wall_h": round(DAY_S * 200.0 / rate / 3600.0, 1)}
    if runs:
        r = runs[-1]
        day, per_window = DAY_S * 200.0, r["samples"] / r["windows"]
        held = r["input_bytes_per_sample"] * day + r["record_bytes"] * day / per_window
        out["extrapolated_24h"]["whole_held_gb"] = round(held / 1e9, 2)
    return out


def main(json: bool = False, minutes=(1, 5, 10), whole_min=(1, 3)) -> dict:
    """Run and print the figures (or return the object for --json)."""
    res = measure(minutes, whole_min)
    if not json:
        print(f"firmware model, {res['format']}, {res['machine']['cpu']} x"
              f"{res['machine']['cpus']}, Python {res['machine']['python']}")
        print("streaming (Firmware.sample fed by 60 s segments):")
        for r in res["streaming"]:
            print(f"  {r['signal_min']:6.1f} min  {r['samples']:9d} samples  RSS "
                  f"{r['rss_mb']:7.1f} MB  peak {r['peak_rss_mb']:7.1f} MB  "
                  f"{r['samples_per_s']:8.1f} samples/s")
        for r in res["whole"]:
            print(f"  Target.run whole {r['signal_min']:g} min: holds "
                  f"{r['input_bytes_per_sample']} B/sample of inputs + {r['record_bytes']} B "
                  f"per window record; RSS {r['rss_before_run_mb']} -> {r['rss_after_run_mb']} "
                  f"MB, peak {r['peak_before_run_mb']} -> {r['peak_after_run_mb']} MB, "
                  f"{r['samples_per_s']} samples/s")
        print("extrapolated to 24 h: " + ", ".join(f"{k} {v}" for k, v in
                                                  res["extrapolated_24h"].items()))
    return res


def _cli(argv) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.longrun", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true")
    p.add_argument("--minutes", default="1,5,10", help="streaming checkpoints, minutes")
    p.add_argument("--whole", default="1,3", help="Target.run lengths, minutes ('' for none)")
    a = p.parse_args(argv)
    nums = lambda s: tuple(float(x) for x in s.split(",") if x)     # noqa: E731
    res = main(json=a.json, minutes=nums(a.minutes), whole_min=nums(a.whole))
    if a.json:
        print(jsonlib.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(_cli(sys.argv[1:]))
