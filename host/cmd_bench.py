"""`rotorfdi bench formats|kernels|sim [--json]`: the benchmarks, ratios measured in one run."""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import sys

__all__ = ["add_parser", "run", "main"]

SUITES = {"formats": "benchmarks.formats", "kernels": "benchmarks.kernels", "sim": "benchmarks.sim",
          "firmware": "benchmarks.firmware", "fast": "benchmarks.fast"}


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark suite", description=__doc__)
    p.add_argument("suite", choices=sorted(SUITES))
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    module = importlib.import_module(SUITES[args.suite])
    result = module.main(json=args.json)
    if args.json:
        json.dump({"suite": args.suite, "machine": _machine(), "results": result}, sys.stdout)
        sys.stdout.write("\n")
    return 0


def _machine() -> dict:
    import os
    return {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count()}


def main(argv: list[str]) -> int:
    """Entry of ``python -m benchmarks``."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return run(parser.parse_args(["bench", *argv]))
