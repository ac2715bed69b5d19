"""Long runs: does the firmware model's memory grow with the length of the recording?

    python -m benchmarks.longrun [--json] [--minutes 10,60,1440] [--whole 1,3] [--format c3x]

The signal is generated streaming: consecutive 60 s ``host.sim.simulate`` segments of the rotor
kit (normal condition) shifted onto one continuous time base, each with its own seed, so no
more than one segment is ever held.  (Segments are independent simulations: at each boundary
the rotor phase jumps, which the keyphasor sees as one irregular revolution per minute.)

Two measurements, the CT tables of tests/data/bad/good_tables.bin (window 32), compiled ISR:

* **streaming**: ``firmware_model.run`` fed the segments one by one, each diagnosis record
  counted and dropped, as a host that writes the log and forgets it.  Resident set size
  (``/proc/self/statm``) and peak RSS (``resource.getrusage``) are taken when the run asks
  for the segment after each checkpoint of signal time (everything before it is processed).
* **whole**: ``Target.run`` on one in-memory recording of each length, in a forked child per
  length: the bytes it holds per sample (the recording and the staged inputs, counted with
  ``nbytes``) and per window record (``sys.getsizeof`` of the record and its contents), and
  RSS / peak RSS before and after the run (the simulator's own peak comes before the run).

Wall time is mostly the simulator's (about 100 x real time on one core); the firmware's own
share is reported separately.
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

from firmware_model.target import Target, TargetConfig, TargetRun, run
from host.recording import Recording
from host.sim import simulate

__all__ = ["signal_chunks", "measure", "main"]

TABLES = Path(__file__).resolve().parent.parent / "tests" / "data" / "bad" / "good_tables.bin"
SEGMENT_S = 60.0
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


def streaming(checkpoints_min, fmt: str = "c3x") -> list[dict]:
    """RSS at each checkpoint (minutes of signal) of one replay through firmware_model.run."""
    marks = sorted(float(m) * 60.0 for m in checkpoints_min)
    rows, clock = [], {"samples": 0, "windows": 0, "sim_s": 0.0}
    start = time.perf_counter()

    def chunks():
        source = signal_chunks(marks[-1])
        while True:
            t = time.perf_counter()
            chunk = next(source, None)
            clock["sim_s"] += time.perf_counter() - t
            while marks and clock["samples"] >= int(round(marks[0] * 200.0)):
                wall = time.perf_counter() - start
                firmware = wall - clock["sim_s"]
                rows.append({"signal_min": marks.pop(0) / 60.0, "samples": clock["samples"],
                             "windows": clock["windows"], "rss_mb": round(rss_mb(), 1),
                             "peak_rss_mb": round(peak_mb(), 1), "wall_s": round(wall, 1),
                             "firmware_wall_s": round(firmware, 1),
                             "firmware_realtime_factor": round(
                                 clock["samples"] / 200.0 / firmware, 1)})
            if chunk is None:
                return
            clock["samples"] += chunk.n
            yield chunk

    for _ in run(chunks(), TABLES.read_bytes(), config=TargetConfig(fmt=fmt, settle_s=2.0)):
        clock["windows"] += 1
    return rows


def _whole_child(minutes: float, fmt: str, queue) -> None:
    parts = list(signal_chunks(minutes * 60.0))
    rec = Recording(0.0, parts[0].fs, np.concatenate([p.y1 for p in parts]),
                    np.concatenate([p.y2 for p in parts]),
                    np.concatenate([p.keyphasor for p in parts]), dict(parts[0].metadata))
    del parts
    target = _target(fmt)
    staged = TargetRun(target, target.tables.config, [rec], ("whole",), None, None).inputs([rec])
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


def whole(lengths_min, fmt: str = "c3x") -> list[dict]:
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


def measure(minutes=(1, 5, 10), whole_min=(1, 3), fmt: str = "c3x") -> dict:
    """Both measurements, with the machine they ran on."""
    out = {"machine": {"python": platform.python_version(), "cpu": platform.processor()
                       or platform.machine(), "cpus": os.cpu_count(),
                       "system": platform.platform()},
           "format": fmt, "streaming": streaming(minutes, fmt) if minutes else [],
           "whole": whole(whole_min, fmt) if whole_min else []}
    stream = out["streaming"]
    if len(stream) > 1:
        a, b = stream[0], stream[-1]
        out["streaming_rss_growth_mb"] = round(b["rss_mb"] - a["rss_mb"], 1)
    return out


def main(json: bool = False, minutes=(1, 5, 10), whole_min=(1, 3), fmt: str = "c3x") -> dict:
    """Run and print the figures (or return the object for --json)."""
    res = measure(minutes, whole_min, fmt)
    if not json:
        print(f"firmware model, {res['format']}, {res['machine']['cpu']} x"
              f"{res['machine']['cpus']}, Python {res['machine']['python']}")
        print("streaming (firmware_model.run fed by 60 s segments):")
        for r in res["streaming"]:
            print(f"  {r['signal_min']:7.1f} min  {r['samples']:10d} samples  RSS "
                  f"{r['rss_mb']:7.1f} MB  peak {r['peak_rss_mb']:7.1f} MB  firmware "
                  f"{r['firmware_realtime_factor']:7.1f} x real time  (wall {r['wall_s']} s)")
        if "streaming_rss_growth_mb" in res:
            print(f"  RSS growth from the first to the last checkpoint: "
                  f"{res['streaming_rss_growth_mb']} MB")
        for r in res["whole"]:
            print(f"  Target.run whole {r['signal_min']:g} min: holds "
                  f"{r['input_bytes_per_sample']} B/sample of inputs + {r['record_bytes']} B "
                  f"per window record; RSS {r['rss_before_run_mb']} -> {r['rss_after_run_mb']} "
                  f"MB, peak {r['peak_before_run_mb']} -> {r['peak_after_run_mb']} MB, "
                  f"{r['samples_per_s']} samples/s")
    return res


def _cli(argv) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.longrun", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true")
    p.add_argument("--minutes", default="1,5,10", help="streaming checkpoints, minutes")
    p.add_argument("--whole", default="1,3", help="Target.run lengths, minutes ('' for none)")
    p.add_argument("--format", default="c3x", help="firmware number format (default c3x)")
    a = p.parse_args(argv)
    nums = lambda s: tuple(float(x) for x in s.split(",") if x)     # noqa: E731
    res = main(json=a.json, minutes=nums(a.minutes), whole_min=nums(a.whole), fmt=a.format)
    if a.json:
        print(jsonlib.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(_cli(sys.argv[1:]))
