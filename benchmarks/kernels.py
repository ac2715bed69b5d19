"""Samples per second of the SVF + RLS chain (both probes, CT model) per format.

One stream, the counting path (dsp.chain.ct_step over the Arith interface: one Python call per
primitive, mnemonics counted), all formats measured in one run so the ratios to float64 are
comparable.  Also reported: primitives per sample and, for scale, the same chain on a batch of
``BATCH`` streams (samples/s summed over the streams).  Input: a 200 Hz run-up record generated
here (Jeffcott response approximated by the 1X steady state; the numbers only feed the chain).
"""

from __future__ import annotations

import time

import numpy as np

from dsp import chain
from dsp.formats import make_arith

__all__ = ["measure", "main"]

FORMATS = ("float64", "ieee32", "c3x", "q8.24")
BATCH = 64
RATE_HZ = 200.0       # the record's sample rate (the paper's acquisition rate)


def chain_record(n: int, batch: tuple = ()) -> dict:
    """A chain input record of n samples (a speed ramp from 30 Hz), broadcast to ``batch``."""
    t = np.arange(n) / RATE_HZ
    w = 2 * np.pi * (30.0 + 0.5 * t)
    phi = np.mod(2 * np.pi * (30.0 * t + 0.25 * t ** 2), 2 * np.pi)
    ones = np.ones(batch)
    rec = {"y1": 0.3 * np.cos(phi + 0.6), "y2": 0.3 * np.sin(phi + 0.6), "phi": phi,
           "dphi": w, "ddphi": np.full(n, np.pi)}
    return {k: v[(...,) + (None,) * len(batch)] * ones for k, v in rec.items()}


def _rate(ar, rec: dict, cfg, min_seconds: float) -> tuple[float, float]:
    """(samples/s, primitives per sample) of ct_step on ``rec``, repeating for min_seconds."""
    st = chain.ct_init(cfg, ar=ar, batch=rec["y1"].shape[1:])
    words = [{k: ar.encode(v[i]) for k, v in rec.items()} for i in range(len(rec["y1"]))]
    chain.ct_step(st, words[0], ar=ar)                              # warm-up
    ar.reset_counts()
    n, start = 0, time.perf_counter()
    while True:
        chain.ct_step(st, words[n % len(words)], ar=ar)
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return n / elapsed, sum(ar.counts.values()) / n


def measure(min_seconds: float = 1.0, rounds: int = 3) -> dict:
    """{format: {samples_per_s, primitives_per_sample, batch_samples_per_s, ratio_to_float64}}.

    Formats are measured round-robin, ``rounds`` times each, and the best round is kept, so a
    burst of load from other processes does not bias one format's ratio.
    """
    cfg = chain.CtConfig(fs=RATE_HZ, cutoff=2 * np.pi * 30, p0=10.0, speed_unit=2 * np.pi * 100)
    one, many = chain_record(200), chain_record(50, (BATCH,))
    fmts = []
    for fmt in FORMATS:
        try:
            make_arith(fmt)
        except ImportError:
            continue
        fmts.append(fmt)
    best = {f: [0.0, 0.0, 0.0] for f in fmts}
    for _ in range(rounds):
        for fmt in fmts:
            rate, prims = _rate(make_arith(fmt), one, cfg, min_seconds / rounds)
            batch_rate, _ = _rate(make_arith(fmt), many, cfg, min_seconds / (2 * rounds))
            b = best[fmt]
            best[fmt] = [max(b[0], rate), prims, max(b[2], BATCH * batch_rate)]
    results = {f: {"samples_per_s": b[0], "primitives_per_sample": b[1],
                   "batch_streams": BATCH, "batch_samples_per_s": b[2]} for f, b in best.items()}
    base = results["float64"]["samples_per_s"]
    for fmt, entry in results.items():
        if fmt != "float64":
            entry["ratio_to_float64"] = entry["samples_per_s"] / base
    return results


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    results = measure()
    if not json:
        print("SVF + RLS chain (CT model, both probes) on the counting path, one Python call per "
              "primitive: the host emulator's speed, not the chip's (its cycles: rotorfdi bench "
              "firmware; the compiled chain: rotorfdi bench fast)")
        print(f"{'format':<8} {'samples/s':>10} {'x real time':>12} {'vs float64':>11} "
              f"{'prims/sample':>13} {'batch x' + str(BATCH) + ' samples/s':>24}")
        for fmt, e in results.items():
            ratio = e.get("ratio_to_float64", 1.0)
            print(f"{fmt:<8} {e['samples_per_s']:>10,.0f} {e['samples_per_s'] / RATE_HZ:>12.2f} "
                  f"{ratio:>10.3f}x {e['primitives_per_sample']:>13.0f} "
                  f"{e['batch_samples_per_s']:>24,.0f}")
        print(f"(x real time: samples/s over the {RATE_HZ:g} Hz acquisition rate)")
    return results
