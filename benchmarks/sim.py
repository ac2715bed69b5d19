"""Simulator speed: simulated seconds per wall second per rig, and the paper's protocol time.

``python -m benchmarks sim`` (or ``rotorfdi bench sim``). The protocol is the paper's for the
kit: 6 conditions x (1 training + 5 recall restarts) x 12 s, written as CSV files.
"""

from __future__ import annotations

import tempfile
import time

from host.sim import RIGS, simulate, simulate_protocol

__all__ = ["measure", "main"]


def measure(seconds: float = 12.0) -> dict:
    """Time every condition of every rig once (after a warm-up), then the kit protocol."""
    simulate("rotor-kit", "normal", seconds=1.0)          # numba compile / cache load
    rates = {}
    for name, rig in RIGS.items():
        start = time.perf_counter()
        for condition in rig.conditions:
            simulate(rig, condition, seconds=seconds, seed=1)
        wall = time.perf_counter() - start
        rates[name] = {"simulated_s_per_wall_s": len(rig.conditions) * seconds / wall,
                       "files": len(rig.conditions), "seconds_per_file": seconds,
                       "settle_s_per_file": rig.settle_s}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        paths = simulate_protocol("rotor-kit", tmp, restarts=5, seconds=seconds, seed=0)
        protocol_s = time.perf_counter() - start
    return {"rigs": rates, "kit_protocol": {"files": len(paths), "wall_s": protocol_s,
                                            "limit_s": 30.0}}


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    results = measure()
    if not json:
        for name, row in results["rigs"].items():
            print(f"{name:<10} {row['simulated_s_per_wall_s']:8.1f} simulated s / wall s "
                  f"({row['files']} files x {row['seconds_per_file']:g} s)")
        proto = results["kit_protocol"]
        print(f"kit protocol: {proto['files']} files in {proto['wall_s']:.2f} s "
              f"(limit {proto['limit_s']:g} s)")
    return results
