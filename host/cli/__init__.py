"""`rotorfdi` command line: one parser, one subcommand module each (host/cli/cmd_*.py).

Exit codes (docs/design.md "The command line"): 0 success, 1 bad input (one line naming the file and
field or line, no traceback), 2 usage error.  ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from host.errors import MissingExtra

__all__ = ["main", "build_parser", "command_names"]

# Subcommand modules, each with add_parser(subparsers) and run(args) -> int.
SUBCOMMANDS = tuple(f"host.cli.cmd_{name}" for name in (
    "demo", "simulate", "import", "train", "evaluate", "report", "resample", "fleet", "run",
    "paper", "bench", "tables", "ranges", "firmware"))

EXAMPLES = """examples:
  rotorfdi demo                       the main job on the built-in simulated rotor kit
  rotorfdi simulate --rig rotor-kit --condition imbalance --seconds 12 --seed 3 --out rec.csv
  rotorfdi bench formats --json       primitive ops/s per number format
"""


def build_parser() -> argparse.ArgumentParser:
    """The whole parser.  It imports each subcommand module, so those keep their heavy imports
    (numba, scipy, matplotlib, the firmware) inside their run functions: start-up stays quick
    (tests/test_layering.py holds it, ``rotorfdi bench startup`` measures it)."""
    parser = argparse.ArgumentParser(
        prog="rotorfdi", description="On-line rotor fault diagnosis on an emulated TMS320C32.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(sub)
    for command in _subparsers(parser):     # --debug after the subcommand too
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show tracebacks on errors")
    return parser


def _subparsers(parser: argparse.ArgumentParser):
    """Every parser below ``parser`` (subcommands and their own subcommands)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                yield child
                yield from _subparsers(child)


def command_names() -> list[str]:
    """The subcommands, in the order ``rotorfdi --help`` lists them."""
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(action.choices)


def _message(exc: BaseException) -> str:
    """One line: an OS error names its file first (``FILE: No such file or directory``)."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc)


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
    except (OSError, ValueError, MissingExtra) as exc:
        if args.debug:
            raise
        print(f"rotorfdi {args.command}: error: {_message(exc)}", file=sys.stderr)
        return 1

