"""Simulator speed: simulated seconds per wall second per rig and physics, and the protocol time.

``python -m benchmarks sim`` (or ``rotorfdi bench sim``). Each physics is timed after a warm-up
call (numba compile or cache load; for ROSS also the import and the first FE build, reported as
``first_call_s``). The protocol is the paper's for the kit: 6 conditions x (1 training + 5
recall restarts) x 12 s, written as CSV files, with the Jeffcott physics. ROSS needs the
``ross`` extra; without it its rows say so.
"""

from __future__ import annotations

import tempfile
import time

from host.errors import MissingExtra
from host.sim import PHYSICS, RIGS, simulate, simulate_protocol

__all__ = ["measure", "main"]


def _rates(physics: str, seconds: float) -> dict:
    start = time.perf_counter()
    simulate("rotor-kit", "normal", seconds=1.0, physics=physics)     # compile, import, build
    out = {"first_call_s": time.perf_counter() - start}
    for name, rig in RIGS.items():
        start = time.perf_counter()
        for condition in rig.conditions:
            simulate(rig, condition, seconds=seconds, seed=1, physics=physics)
        wall = time.perf_counter() - start
        out[name] = {"simulated_s_per_wall_s": len(rig.conditions) * seconds / wall,
                     "files": len(rig.conditions), "seconds_per_file": seconds,
                     "settle_s_per_file": rig.settle_s}
    return out


def measure(seconds: float = 12.0) -> dict:
    """Time every condition of every rig once per physics, then the kit protocol."""
    physics = {}
    for name in PHYSICS:
        try:
            physics[name] = _rates(name, seconds)
        except MissingExtra as exc:
            physics[name] = {"missing": str(exc)}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        paths = simulate_protocol("rotor-kit", tmp, restarts=5, seconds=seconds, seed=0)
        protocol_s = time.perf_counter() - start
    return {"physics": physics, "kit_protocol": {"files": len(paths), "wall_s": protocol_s,
                                                 "limit_s": 30.0}}


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    results = measure()
    if not json:
        for physics, rows in results["physics"].items():
            if "missing" in rows:
                print(f"{physics:<9} {rows['missing']}")
                continue
            print(f"{physics:<9} first call {rows['first_call_s']:.1f} s")
            for name in RIGS:
                row = rows[name]
                print(f"  {name:<10} {row['simulated_s_per_wall_s']:8.1f} simulated s / wall s "
                      f"({row['files']} files x {row['seconds_per_file']:g} s)")
        proto = results["kit_protocol"]
        print(f"kit protocol (jeffcott): {proto['files']} files in {proto['wall_s']:.2f} s "
              f"(limit {proto['limit_s']:g} s)")
    return results
