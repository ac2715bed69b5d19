"""`rotorfdi demo`: the main job on the built-in simulated rotor kit.

What it runs grows with the project; today: the number formats side by side (the firmware's
elementary routines in c3x, ieee32 and fixed point against float64, with their instruction
counts), then, when the simulator is installed, a simulated rotor-kit recording per condition.
"""

from __future__ import annotations

import numpy as np

from dsp.arith import make_arith

__all__ = ["add_parser", "run"]

FORMATS = ("c3x", "ieee32", "q8.24")
ROUTINES = (("recip", 0.05, 100.0), ("sqrt", 0.01, 100.0), ("exp", -5.0, 4.0),
            ("sin", -30.0, 30.0), ("cos", -30.0, 30.0))


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="run the end-to-end demo on the simulated rotor kit",
                       description=__doc__)
    p.add_argument("--quick", action="store_true", help="smaller run")
    p.add_argument("--out", default="rotorfdi-demo", help="output folder (default %(default)s)")
    p.set_defaults(run=run)


def run(args) -> int:
    n = 200 if args.quick else 2000
    ref = make_arith("float64")
    print("Firmware elementary routines vs float64 (max error over the domain; cycles-to-be: counts)")
    print(f"{'routine':<7} {'domain':<16} " + " ".join(f"{f:>22}" for f in FORMATS))
    for name, lo, hi in ROUTINES:
        x = np.linspace(lo, hi, n)
        cells = []
        for fmt in FORMATS:
            ar = make_arith(fmt)
            words = ar.encode(x)
            got = np.asarray(ar.to_float(getattr(ar, name)(ar.load(words))), dtype=np.float64)
            want = getattr(ref, name)(np.asarray(ar.decode(words), dtype=np.float64))
            rel = name in ("recip", "sqrt", "exp")
            err = np.max(np.abs(got - want) / (np.abs(want) if rel else 1.0))
            ops = sum(ar.counts.values())
            cells.append(f"{err:9.2e} {'rel' if rel else 'abs'} {ops:4d} ops")
        print(f"{name:<7} [{lo:g}, {hi:g}]".ljust(25) + " ".join(f"{c:>22}" for c in cells))
    return 0
