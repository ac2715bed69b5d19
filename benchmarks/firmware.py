"""`rotorfdi bench firmware`: the firmware model's speed against real time, per number format.

Replays simulated rotor-kit records through the TMS320C32 model (c3x tables from a quick
training) and reports samples per wall second, the real-time factor (signal seconds per wall
second: > 1 is faster than the chip) for one stream and for a batch of streams, and the cycles
the chip would spend (mean sample period), all measured in one run.
"""

from __future__ import annotations

import time

from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S
from host.paper import paper_config
from host.sim import simulate
from host.train import export, train

__all__ = ["measure", "main"]

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")


def measure(seconds: float = 4.0, formats=("float64", "c3x")) -> dict:
    """Samples/s and real-time factor of Target.run per format: one stream at the top level,
    six streams under ``batch6``; ``ratio`` = c3x / float64 real-time factor (one stream)."""
    cfg = paper_config("ct")
    training = [simulate("rotor-kit", c, seconds=SETTLE_S + 6.0, seed=3) for c in CONDITIONS]
    tables = load_tables(export(train(training, cfg, seed=0, epochs=3), "c3x"))
    recs = [simulate("rotor-kit", c, seconds=seconds, seed=3, restart=1) for c in CONDITIONS]
    out = {}
    for fmt in formats:
        entry = {}
        for batch in (len(recs), 1):
            target = Target(TargetConfig(fmt=fmt, settle_s=SETTLE_S))
            target.boot(tables)
            target.run(recs[:batch])                       # warm-up: JIT and caches
            start = time.perf_counter()
            trace = target.run(recs[:batch])
            wall = time.perf_counter() - start
            samples = trace.samples                        # every stream's periods
            row = {"samples_per_s": samples / wall,
                   "realtime_factor": samples / recs[0].fs / wall,
                   "mean_period_cycles": trace.isr.mean, "worst_period_cycles": trace.isr.max,
                   "budget_cycles": trace.isr.budget}
            if batch == 1:
                entry.update(row)
            else:
                entry[f"batch{batch}"] = row
        out[fmt] = entry
    out["ratio"] = out["c3x"]["realtime_factor"] / out["float64"]["realtime_factor"]
    return out


def main(json: bool = False) -> dict:
    """Run and print (or return the object for --json)."""
    res = measure()
    if not json:
        print(f"{'format':<8} {'streams':>7} {'samples/s':>12} {'x real time':>12} {'cycles/period':>14}")
        for fmt in ("float64", "c3x"):
            many = len(CONDITIONS)
            for streams, row in ((1, res[fmt]), (many, res[fmt][f"batch{many}"])):
                print(f"{fmt:<8} {streams:>7} {row['samples_per_s']:>12,.0f} "
                      f"{row['realtime_factor']:>12.2f} {row['mean_period_cycles']:>14,.0f}")
        print(f"c3x / float64 real-time factor (one stream): {res['ratio']:.2f}")
    return res
