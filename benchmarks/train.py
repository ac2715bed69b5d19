"""`rotorfdi bench train [--json]`: the training stage's wall time on the paper's training set.

For each rig and model: the paper protocol's training records (seed 1, one 14 s record per
condition, host.paper.protocol_recordings), one untimed warm-up call (numba caches, imports),
then ``host.train.train`` timed whole, and the window features alone (``training_windows``,
the part that runs the firmware kernels) timed apart; the rest is DI, scaling and SONFIN.
Each figure is the median of ``repeats`` calls.
"""

from __future__ import annotations

import statistics
import time

from host.paper import paper_config, protocol_recordings
from host.train import train, training_windows

__all__ = ["measure", "main"]

CASES = (("rotor-kit", "ct"), ("rotor-kit", "dt"), ("fan", "ct"), ("fan", "dt"))


def _median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def measure(repeats: int = 3) -> list[dict]:
    """Per case: {rig, model, windows, features_s, total_s, rest_s, rules}."""
    out = []
    for rig, model in CASES:
        training, _ = protocol_recordings(rig, seed=1, restarts=1)
        cfg = paper_config(model)
        trained = train(training, cfg, seed=1)                       # warm-up, not timed
        features_s = _median_s(lambda: training_windows(training, cfg), repeats)
        total_s = _median_s(lambda: train(training, cfg, seed=1), repeats)
        out.append({"rig": rig, "model": model, "windows": int(len(trained.features.x)),
                    "features_s": features_s, "total_s": total_s,
                    "rest_s": total_s - features_s, "rules": int(trained.network.n_rules)})
    return out


def main(json: bool = False) -> list[dict]:
    """Run and print a table (or return the rows for --json)."""
    rows = measure()
    if not json:
        print("training stage, paper training set (seed 1), median of 3 warm calls, wall s")
        print(f"{'rig, model':<14}{'windows':>8}{'features':>10}{'DI+scaling+SONFIN':>19}"
              f"{'total':>8}{'rules':>7}")
        for r in rows:
            print(f"{r['rig'] + ', ' + r['model']:<14}{r['windows']:>8}{r['features_s']:>10.2f}"
                  f"{r['rest_s']:>19.2f}{r['total_s']:>8.2f}{r['rules']:>7}")
    return rows
