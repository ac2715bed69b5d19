"""`rotorfdi bench fleet [--json]`: ``rotorfdi fleet`` throughput with 1 and 2 workers, and the
worker's memory on a long recording.

Archive: 24 simulated rotor-kit recordings of 60 s (the six conditions, four seeds each),
replayed against the CT tables of tests/data/bad/good_tables.bin (window 32), c3x, on a
LocalCluster of 1 then of 2 worker processes in the same run; each figure is the whole command's
wall time (cluster start-up included, as a user sees it): recordings/s, signal seconds per wall
second (x real time) and the 2-worker / 1-worker scaling ratio; ``task_s`` sums the tasks' own
wall times (what the workers spent in the replays, start-up excluded).  Memory: one 30 min recording
on one worker with 60 s chunks and with the whole recording as one chunk; the task reports the
worker's resident set size (/proc/self/statm) before the replay, after the first chunk and the
largest after any chunk, and the worker process's peak (VmHWM; a fresh 1-worker cluster per
run, so it is this replay's and the worker's start-up's).
"""

from __future__ import annotations

import contextlib
import io
import json as jsonlib
import os
import tempfile
import time
from pathlib import Path

__all__ = ["measure", "main"]

TABLES = Path(__file__).resolve().parent.parent / "tests" / "data" / "bad" / "good_tables.bin"
CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")


def _fleet(argv) -> dict:
    """``rotorfdi fleet ... --json`` in this process: its summary and wall time."""
    from host import cli
    out = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out):
        code = cli.main(["fleet", "--tables", str(TABLES), *argv, "--json"])
    wall = time.perf_counter() - start
    if code != 0:
        raise RuntimeError(f"rotorfdi fleet exited {code}")
    return {"summary": jsonlib.loads(out.getvalue()), "wall_s": wall}


def measure(recordings: int = 24, seconds: float = 60.0, long_min: float = 30.0) -> dict:
    """Throughput per worker count, scaling ratio, worker RSS on the long recording."""
    from host.recording import write_recording
    from host.sim import simulate

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        arch = d / "archive"
        arch.mkdir()
        for i in range(recordings):
            rec = simulate("rotor-kit", CONDITIONS[i % 6], seconds=seconds, seed=100 + i,
                           restart=1)
            write_recording(rec, arch / f"rec{i:03d}.csv")
        rows = []
        for workers in (1, 2):
            got = _fleet([str(arch), "--workers", str(workers), "--out", str(d / f"w{workers}")])
            n = got["summary"]["totals"]["ok"]
            signal_s = got["summary"]["totals"]["signal_s"]
            rows.append({"workers": workers, "recordings": n, "signal_s": signal_s,
                         "wall_s": round(got["wall_s"], 2),
                         "task_s": round(sum(r["wall_s"] for r in
                                             got["summary"]["recordings"]), 2),
                         "recordings_per_s": round(n / got["wall_s"], 3),
                         "x_real_time": round(signal_s / got["wall_s"], 1)})
        long = d / "long.csv"
        write_recording(simulate("rotor-kit", "imbalance", seconds=long_min * 60.0, seed=7,
                                 restart=1), long)
        memory = []
        for chunk_s in (60.0, long_min * 60.0):
            got = _fleet([str(long), "--workers", "1", "--chunk-s", str(chunk_s),
                          "--out", str(d / f"long{int(chunk_s)}")])
            row = got["summary"]["recordings"][0]
            memory.append({"chunk_s": chunk_s, "signal_min": long_min,
                           "file_mb": round(long.stat().st_size / 1e6, 1),
                           "rss_start_mb": row["rss_start_mb"],
                           "rss_first_chunk_mb": row["rss_first_chunk_mb"],
                           "rss_peak_mb": row["rss_peak_mb"],
                           "worker_peak_mb": row["worker_peak_mb"]})
    return {"throughput": rows,
            "scaling_2_over_1": round(rows[1]["recordings_per_s"] / rows[0]["recordings_per_s"],
                                      2),
            "memory": memory, "load_average": [round(x, 2) for x in os.getloadavg()]}


def main(json: bool = False) -> dict:
    """Run and print (or return the result for --json)."""
    out = measure()
    if not json:
        print("rotorfdi fleet, 24 x 60 s rotor-kit recordings, c3x, whole command wall time")
        print(f"{'workers':>7}{'recordings/s':>14}{'x real time':>13}{'wall s':>9}"
              f"{'task s':>9}")
        for r in out["throughput"]:
            print(f"{r['workers']:>7}{r['recordings_per_s']:>14.3f}{r['x_real_time']:>13.1f}"
                  f"{r['wall_s']:>9.1f}{r['task_s']:>9.1f}")
        print(f"scaling 2 workers / 1: {out['scaling_2_over_1']:.2f}   "
              f"load average {out['load_average']}")
        for m in out["memory"]:
            print(f"{m['signal_min']:.0f} min recording ({m['file_mb']} MB CSV), chunks of "
                  f"{m['chunk_s']:.0f} s: worker RSS {m['rss_start_mb']} MB before, "
                  f"{m['rss_first_chunk_mb']} MB after the first chunk, at most "
                  f"{m['rss_peak_mb']} MB after any, process peak {m['worker_peak_mb']} MB")
    return out
