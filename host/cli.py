"""`rotorfdi` command line: one parser, one subcommand module each (host/cmd_*.py).

Exit codes (docs/design.md "The command line"): 0 success, 1 bad input (one line naming the file and
field or line, no traceback), 2 usage error.  ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

__all__ = ["main", "build_parser"]

# Subcommand modules, each with add_parser(subparsers) and run(args) -> int.
SUBCOMMANDS = ("host.cmd_demo", "host.cmd_simulate", "host.cmd_import", "host.cmd_train",
               "host.cmd_evaluate", "host.cmd_report", "host.cmd_resample",
               "host.cmd_run", "host.cmd_paper", "host.cmd_bench", "host.cmd_tables")

EXAMPLES = """examples:
  rotorfdi demo                       the main job on the built-in simulated rotor kit
  rotorfdi simulate --rig rotor-kit --condition imbalance --seconds 12 --seed 3 --out rec.csv
  rotorfdi bench formats --json       primitive ops/s per number format
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotorfdi", description="On-line rotor fault diagnosis on an emulated TMS320C32.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:      # a real import error inside an existing module
                raise
            continue                  # subcommand not built yet
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except BrokenPipeError:          # the reader went away (e.g. `| head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("rotorfdi: interrupted", file=sys.stderr)
        return 130
    except (OSError, ValueError) as exc:
        if args.debug:
            raise
        print(f"rotorfdi {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
