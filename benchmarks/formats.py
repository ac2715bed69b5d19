"""Primitive ops per second for each number format and path.

Paths measured in one run, so the ratios are comparable:
  compiled  c3x ADDF/MPYF called from numba code (what the firmware's compiled loop runs on)
  scalar    one Python-level call per op (dsp.formats.c3x.addf, dsp.formats.fixed.add,
            numpy float64 scalar)
  batch     one call on 1000 streams, reported per element
  counting  the Arith interface the kernels use (one call per op, mnemonics counted)
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from dsp.formats import c3x, fixed, make_arith
from dsp.formats.fixed import Overflow, QFormat, Rounding

__all__ = ["measure", "main"]

BATCH = 1000


def _rate(fn, ops_per_call: int, min_seconds: float = 0.2) -> float:
    """ops/s of fn(): repeat until min_seconds has elapsed (after one warm-up call)."""
    fn()
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return n * ops_per_call / elapsed


@njit(cache=True)
def _c3x_chain(a, b, n):
    """n dependent ADDF + n dependent MPYF, compiled (a loop-carried chain, not hoistable)."""
    acc = a
    prod = b
    for _ in range(n):
        acc, _st = c3x.addf_st(acc, b)
        prod, _st = c3x.mpyf_st(prod, a)
    return acc, prod


@njit(cache=True)
def _f64_chain(a, b, n):
    acc = a
    prod = b
    for _ in range(n):
        acc = acc + b
        prod = prod * a
    return acc, prod


def measure(min_seconds: float = 0.2) -> dict:
    """Return {format: {path: ops_per_s}} plus ratios to float64 on the same path."""
    rng = np.random.default_rng(1)
    one_c3x, eps = c3x.ldf(c3x.encode(1.0000001)), c3x.ldf(c3x.encode(1e-3))
    words = c3x.encode(rng.uniform(-10, 10, BATCH))
    ra, rb = c3x.ldf(words), c3x.ldf(words[::-1].copy())
    fa, fb = rng.uniform(-10, 10, BATCH), rng.uniform(-10, 10, BATCH)
    x64, y64 = float(fa[0]), float(fb[0])
    n_chain = 200_000
    results = {
        "float64": {
            "compiled": _rate(lambda: _f64_chain(1.0000001, 1e-3, n_chain), 2 * n_chain,
                              min_seconds),
            "scalar": _rate(lambda: (x64 + y64, x64 * y64), 2, min_seconds),
            "batch": _rate(lambda: (fa + fb, fa * fb), 2 * BATCH, min_seconds),
        },
        "c3x": {
            "compiled": _rate(lambda: _c3x_chain(one_c3x, eps, n_chain), 2 * n_chain, min_seconds),
            "scalar": _rate(lambda: (c3x.addf(one_c3x, eps), c3x.mpyf(one_c3x, eps)), 2,
                            min_seconds),
            "batch": _rate(lambda: (c3x.addf(ra, rb), c3x.mpyf(ra, rb)), 2 * BATCH, min_seconds),
        },
        "q8.24": _fixed_rates(fa, fb, min_seconds),
    }
    for fmt in ("float64", "ieee32", "c3x", "q8.24"):
        try:
            ar = make_arith(fmt)
        except ImportError:
            continue
        x, y = ar.const(1.25), ar.const(0.75)
        xb, yb = ar.load(ar.encode(fa / 4)), ar.load(ar.encode(fb / 4))
        entry = results.setdefault(fmt, {})
        entry["counting"] = _rate(lambda: (ar.add(x, y), ar.mul(x, y)), 2, min_seconds)
        entry["counting_batch"] = _rate(lambda: (ar.add(xb, yb), ar.mul(xb, yb)), 2 * BATCH,
                                        min_seconds)
    base = results["float64"]
    for fmt, paths in results.items():
        paths["ratio_to_float64"] = {p: paths[p] / base[p] for p in list(paths)
                                     if p in base and p != "ratio_to_float64"}
    return results


def _fixed_rates(fa, fb, min_seconds: float) -> dict:
    """dsp.formats.fixed add + mul (Q8.24, HALF_UP, SATURATE) on Python ints and int64 batches."""
    q, rnd, sat = QFormat.parse("q8.24"), Rounding.HALF_UP, Overflow.SATURATE
    xa, xb = fixed.from_float(fa / 4, q, rnd, sat), fixed.from_float(fb / 4, q, rnd, sat)
    x, y = int(xa[0]), int(xb[0])
    return {
        "scalar": _rate(lambda: (fixed.add(x, y, q, sat), fixed.mul(x, y, q, q, q, rnd, sat)),
                        2, min_seconds),
        "batch": _rate(lambda: (fixed.add(xa, xb, q, sat), fixed.mul(xa, xb, q, q, q, rnd, sat)),
                       2 * BATCH, min_seconds),
    }


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    results = measure()
    if not json:
        print(f"{'format':<9} {'path':<15} {'ops/s':>14} {'vs float64':>11}")
        for fmt, paths in results.items():
            for path, rate in paths.items():
                if path == "ratio_to_float64":
                    continue
                ratio = paths["ratio_to_float64"].get(path)
                vs_float64 = '' if ratio is None else f'{ratio:>10.3f}x'
                print(f"{fmt:<9} {path:<15} {rate:>14,.0f} {vs_float64}")
    return results
