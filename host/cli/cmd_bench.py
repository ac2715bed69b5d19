"""`rotorfdi bench SUITE [--json]`: the benchmarks, ratios measured in one run.

``--rig``, ``--seeds``, ``--restarts``, ``--variation`` and ``--physics`` apply to the
baseline suite only.  The long-run memory
measurement runs on its own: ``python -m benchmarks.longrun``.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import platform
import sys

from host.sim import PHYSICS, VARIATIONS

__all__ = ["add_parser", "run", "main"]

SUITES = {
    "formats": ("benchmarks.formats", "primitive ops/s per number format"),
    "kernels": ("benchmarks.kernels", "the SVF + RLS chain per format on the counting path"),
    "sim": ("benchmarks.sim", "simulator speed"),
    "firmware": ("benchmarks.firmware", "firmware model against real time"),
    "fast": ("benchmarks.fast", "the compiled CT chain"),
    "baseline": ("benchmarks.baseline", "the practitioner's spectral baseline (nearest "
                                        "centroid, random forest): accuracy per seed"),
    "train": ("benchmarks.train", "the training stage's wall time"),
    "startup": ("benchmarks.startup", "command-line start-up: --help and an argument error "
                                      "in fresh processes"),
    "fleet": ("benchmarks.fleet", "rotorfdi fleet: throughput with 1 and 2 workers, worker RSS"),
    "engines": ("benchmarks.engines", "the compiled ISR = the counting path on the paper's "
                                      "pipeline, every format, and its first compile"),
    "iss": ("benchmarks.iss", "the instruction-set simulator: instructions/s on one core, "
                              "with and without its cycle model"),
    "issmodel": ("benchmarks.issmodel", "the firmware's tapes as C3x programs on the ISS = "
                                        "the c3x model (demo and a design seed), ISS cycles "
                                        "beside the modelled"),
}
"""Every suite: name -> (module with main(json=...), what it measures)."""
# suite settings, passed to the suites that take them
_OPTIONS = ("rig", "seeds", "restarts", "variation", "physics")


def add_parser(sub) -> None:
    suites = "\n".join(f"  {name:<9} {what}" for name, (_, what) in SUITES.items())
    p = sub.add_parser("bench", help="run a benchmark suite (" + ", ".join(SUITES) + ")",
                       description=__doc__ + "\nsuites:\n" + suites,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("suite", choices=SUITES, metavar="SUITE")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--rig", choices=("rotor-kit", "fan"), default=None,
                   help="baseline: the rig (default rotor-kit)")
    p.add_argument("--seeds", metavar="A:B|LIST", default=None,
                   help="baseline: seeds A:B (inclusive) or 1,2,5 (default 1:5, the design seeds)")
    p.add_argument("--restarts", type=int, default=None,
                   help="baseline: recall restarts (default 5, the paper's)")
    p.add_argument("--variation", choices=VARIATIONS, default=None,
                   help="baseline: the bench's variation (default paper; see rotorfdi paper)")
    p.add_argument("--physics", choices=PHYSICS, default=None,
                   help="baseline: the rotor model (default jeffcott; ross needs the ross extra)")
    p.set_defaults(run=run)


def run(args) -> int:
    module = importlib.import_module(SUITES[args.suite][0])
    given = {k: getattr(args, k, None) for k in _OPTIONS if getattr(args, k, None) is not None}
    takes = inspect.signature(module.main).parameters
    wrong = [k for k in given if k not in takes]
    if wrong:
        print(f"rotorfdi bench: error: {', '.join('--' + k for k in wrong)}: not a setting of "
              f"the {args.suite} suite (only of: baseline)", file=sys.stderr)
        return 2
    if "seeds" in given:
        from host.paper import parse_seeds
        try:
            given["seeds"] = parse_seeds(given["seeds"])
        except ValueError as exc:
            print(f"rotorfdi bench: error: {exc}", file=sys.stderr)
            return 2
    if given.get("restarts", 1) < 1:
        print("rotorfdi bench: error: --restarts must be at least 1", file=sys.stderr)
        return 2
    result = module.main(json=args.json, **given)
    if args.json:
        json.dump({"suite": args.suite, "machine": _machine(), "results": result}, sys.stdout)
        sys.stdout.write("\n")
    return 1 if isinstance(result, dict) and result.get("passed") is False else 0


def _machine() -> dict:
    import os
    return {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count()}


def main(argv: list[str]) -> int:
    """Entry of ``python -m benchmarks``."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return run(parser.parse_args(["bench", *argv]))
