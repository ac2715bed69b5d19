"""Samples per second of the compiled CT chain (both probes), per format (dsp.trace.compiled_chain).

One stream, the chain of benchmarks.kernels (same configuration and run-up record), measured in
one run for every format on three paths: the generated straight-line code (dsp.trace.codegen,
the default engine), the tape interpreter (dsp.trace.interp) and the counting path (dsp.chain,
one Python call per primitive).  Reported per format: samples/s of each, the ratio of the
compiled rate to compiled float64 and to the counting path, and the projected time for a day
of 200 Hz data (17.28 M samples).  The first run of a format compiles its generated code (about
a minute for c3x; cached on disk afterwards): that time is reported apart as ``prepare_s``.
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.kernels import chain_record
from dsp import chain
from dsp.formats import make_arith
from dsp.trace import compiled_chain

__all__ = ["measure", "main", "DAY_SAMPLES"]

FORMATS = ("float64", "ieee32", "c3x")
DAY_SAMPLES = 200 * 86_400
_CFG = chain.CtConfig(fs=200.0, cutoff=2 * np.pi * 30, p0=10.0, speed_unit=2 * np.pi * 100)


def _words(fmt: str, n: int) -> dict:
    ar = make_arith(fmt)
    rec = chain._scaled(chain._check_record(chain_record(n)), _CFG.speed_unit)
    return {k: ar.encode(rec[k]) for k in ("y1", "y2", "phi", "dphi", "ddphi")}


def _best(fn, n: int, rounds: int) -> float:
    """Best samples/s of ``rounds`` calls of fn() that each process n samples."""
    best = 0.0
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        best = max(best, n / (time.perf_counter() - t))
    return best


def _counting_rate(fmt: str, n: int) -> float:
    ar = make_arith(fmt)
    st = chain.ct_init(_CFG, ar=ar)
    words = _words(fmt, n)
    samples = [{k: v[i].item() for k, v in words.items()} for i in range(n)]

    def run():
        for x in samples:
            chain.ct_step(st, x, ar=ar)
    return _best(run, n, 2)


def measure(n: int = 200_000, rounds: int = 3) -> dict:
    """{format: {samples_per_s, interp_samples_per_s, counting_samples_per_s, ratio_to_float64,
    speedup_vs_counting, day_seconds, prepare_s, tape_ops}}."""
    results = {}
    for fmt in FORMATS:
        t = time.perf_counter()
        ck = compiled_chain.ct_kernel(_CFG, fmt)
        words = _words(fmt, n)
        ck.run({k: v[:2] for k, v in words.items()}, engine="codegen")   # compile or load
        prepare = time.perf_counter() - t
        ck.run({k: v[:2] for k, v in words.items()}, engine="interp")
        short = {k: v[: n // 10] for k, v in words.items()}
        results[fmt] = {
            "samples_per_s": _best(lambda: ck.run(words, engine="codegen"), n, rounds),
            "interp_samples_per_s": _best(lambda: ck.run(short, engine="interp"), n // 10, rounds),
            "counting_samples_per_s": _counting_rate(fmt, 300),
            "prepare_s": prepare,
            "tape_ops": len(ck.paths[0].ops),
            "primitives_per_sample": sum(ck.paths[0].counts.values()),
        }
    base = results["float64"]["samples_per_s"]
    for e in results.values():
        e["ratio_to_float64"] = e["samples_per_s"] / base
        e["speedup_vs_counting"] = e["samples_per_s"] / e["counting_samples_per_s"]
        e["day_seconds"] = DAY_SAMPLES / e["samples_per_s"]
    return results


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    results = measure()
    if not json:
        print(f"{'format':<8} {'compiled/s':>11} {'vs f64':>7} {'interp/s':>10} "
              f"{'counting/s':>11} {'speedup':>8} {'day (s)':>8} {'prims':>6}")
        for fmt, e in results.items():
            print(f"{fmt:<8} {e['samples_per_s']:>11,.0f} {e['ratio_to_float64']:>6.2f}x "
                  f"{e['interp_samples_per_s']:>10,.0f} {e['counting_samples_per_s']:>11,.0f} "
                  f"{e['speedup_vs_counting']:>7.0f}x {e['day_seconds']:>8.1f} "
                  f"{e['primitives_per_sample']:>6}")
    return results
