"""`rotorfdi bench engines [--json]`: the compiled ISR against the counting path where a test
would be too slow, and what its first compile costs.

tests/test_compiled_isr.py holds the compiled ISR (firmware_model.compiled_isr) to the counting
path record for record and cycle for cycle: the interpreted tapes in every compiled format and
model, the generated machine code (codegen) in every format for CT and in float64 and ieee32
for DT.  Two c3x machine-code cases are left to this suite, because numba takes about two
minutes to compile each on a 2-core machine: the DT pipeline, and the conventional RLS's
den <= 0 safeguard path (a path of its own on the tape).  This suite runs every format of
both models on the paper's pipeline (``host.paper.paper_config``, 1.2 s sets) and the safeguard
on the conventional-RLS DT without the order lanes (as the test keeps it: each safeguard is a
path of its own, and with the order lanes numba took 7.5 min to compile that tape), trained
on seed 3 and replayed on an imbalance record of seed 3, restart 1, with the photo switch blind
for 0.6 s (a keyphasor dropout) and, for the safeguard, a bouncing edge before the keyphasor is
valid (the forcing regressors jump by ~10^7).

Per case: ``equal`` (windows -- features, scores, decision, cycles --, every kernel's calls,
min, max and total, the ISR's cycles, the events, the memory map and the mnemonics), and the
wall seconds of the first run (the tapes traced and compiled to machine code from an empty
cache directory) and of a second, cached run.  ``passed`` is every case equal and the
safeguard taken; the command exits 1 otherwise.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace

import numpy as np

from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S
from host.paper import paper_config
from host.sim import get_rig, simulate
from host.train import export, train

__all__ = ["measure", "main"]

FORMATS = ("c3x", "ieee32", "float64")


def _tables(model: str, **settings):
    recs = [simulate("rotor-kit", c, seconds=SETTLE_S + 6.0, seed=3)
            for c in get_rig("rotor-kit").conditions]
    return load_tables(export(train(recs, paper_config(model, **settings), seed=0, epochs=3),
                              "c3x"))


def _recording(bounce: bool):
    rec = simulate("rotor-kit", "imbalance", seconds=SETTLE_S + 12.0, seed=3, restart=1)
    kp = rec.keyphasor
    kp = kp[(kp < SETTLE_S + 4.0) | (kp > SETTLE_S + 4.6)]
    if bounce:
        tk = rec.t0 + 2 / rec.fs
        kp = np.sort(np.concatenate([kp, [tk - 1e-5, tk + 1e-5]]))
    return replace(rec, keyphasor=kp)


def _trace(tables, rec, fmt: str, engine: str):
    target = Target(TargetConfig(fmt=fmt, settle_s=SETTLE_S, engine=engine))
    target.boot(tables)
    start = time.perf_counter()
    trace = target.run([rec])
    return trace, time.perf_counter() - start


def _same(a, b) -> bool:
    return (a.windows == b.windows and a.kernels == b.kernels and a.isr == b.isr
            and a.events == b.events and a.memory == b.memory and a.mnemonics == b.mnemonics)


def _case(name: str, tables, rec, fmt: str) -> dict:
    want, _ = _trace(tables, rec, fmt, "counting")
    got, first = _trace(tables, rec, fmt, "codegen")
    _, cached = _trace(tables, rec, fmt, "codegen")
    return {"case": name, "format": fmt, "equal": _same(got, want), "windows": len(got.windows),
            "first_run_s": first, "cached_run_s": cached,
            "rls_bad_denominators": want.events.get("rls_bad_denominators", 0)}


def measure() -> dict:
    """The benchmark object (see the module docstring); compiles into a fresh cache."""
    os.environ["ROTORFDI_CACHE"] = tempfile.mkdtemp(prefix="rotorfdi-bench-engines-")
    plain, bouncing = _recording(False), _recording(True)
    cases = []
    for model in ("ct", "dt"):
        tables = _tables(model)
        cases += [_case(model, tables, plain, fmt) for fmt in FORMATS]
    guard = _tables("dt", rls_form="conventional", orders=False)
    cases += [_case("dt-conventional-safeguard", guard, bouncing, fmt) for fmt in ("c3x", "ieee32")]
    safeguard_taken = all(c["rls_bad_denominators"] > 0 for c in cases
                          if c["case"] == "dt-conventional-safeguard")
    return {"cases": cases, "safeguard_taken": safeguard_taken,
            "passed": safeguard_taken and all(c["equal"] for c in cases)}


def main(json: bool = False) -> dict:
    """Run and print (or return the object for --json)."""
    res = measure()
    if not json:
        print("compiled ISR (machine code) against the counting path, paper pipeline, C32-60")
        print(f"{'case':<26} {'format':<8} {'windows':>7} {'equal':>6} {'first run s':>12} "
              f"{'cached s':>9}")
        for c in res["cases"]:
            print(f"{c['case']:<26} {c['format']:<8} {c['windows']:>7} "
                  f"{'yes' if c['equal'] else 'NO':>6} {c['first_run_s']:>12.1f} "
                  f"{c['cached_run_s']:>9.2f}")
        if not res["safeguard_taken"]:
            print("the safeguard record no longer takes the RLS safeguard: pick another")
        print("passed" if res["passed"] else "FAILED")
    return res
