"""`rotorfdi bench startup [--json]`: how long the command line takes to start.

Each command runs ``repeats`` times in a fresh process, as a user types it: ``python -m host.cli
--help``, ``rotorfdi --help``, ``rotorfdi CMD --help`` for every subcommand and one argument
error (``rotorfdi run`` without its arguments, exit 2); ``rotorfdi`` is the console script
beside this interpreter, so an installed venv counts whether or not it is activated.  Reported
per command: median and max wall seconds and the exit code (a command that exits otherwise than
expected stops the suite: a crash is not a fast start), with the machine's load average
(os.getloadavg) before and after, since a loaded machine stretches every figure.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["rotorfdi_command", "commands", "measure", "main"]

REPEATS = 5


def rotorfdi_command() -> list[str]:
    """argv of ``rotorfdi``: the console script beside ``sys.executable`` (a venv's bin/, on PATH
    or not), else the one on PATH, else ``python -m host.cli``."""
    script = shutil.which("rotorfdi", path=str(Path(sys.executable).parent)) \
        or shutil.which("rotorfdi")
    return [script] if script else [sys.executable, "-m", "host.cli"]


def commands() -> list[tuple[list[str], int]]:
    """(argv, expected exit code) of every measured command."""
    from host.cli import command_names
    cli = rotorfdi_command()
    out = [([sys.executable, "-m", "host.cli", "--help"], 0), (cli + ["--help"], 0)]
    out += [(cli + [name, "--help"], 0) for name in command_names()]
    out.append((cli + ["run"], 2))
    return out


def _label(argv: list[str]) -> str:
    head = "python" if argv[0] == sys.executable else os.path.basename(argv[0])
    return " ".join([head, *argv[1:]])


def measure(repeats: int = REPEATS, cmds: list[tuple[list[str], int]] | None = None) -> dict:
    """{"commands": [{command, median_s, max_s, exit, repeats}], "load_before", "load_after"}."""
    cmds = commands() if cmds is None else cmds
    load_before = os.getloadavg()
    rows = []
    for argv, want in cmds:
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            r = subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, text=True)
            times.append(time.perf_counter() - start)
            if r.returncode != want:
                raise RuntimeError(f"{_label(argv)}: exit {r.returncode}, expected {want}: "
                                   f"{r.stderr.strip()[-300:]}")
        rows.append({"command": _label(argv), "median_s": statistics.median(times),
                     "max_s": max(times), "exit": want, "repeats": repeats})
    return {"commands": rows, "load_before": list(load_before),
            "load_after": list(os.getloadavg()), "cores": os.cpu_count()}


def main(json: bool = False, repeats: int = REPEATS, cmds=None) -> dict:
    """Run and print the table (or return the object for --json)."""
    res = measure(repeats, cmds)
    if not json:
        width = max(len(r["command"]) for r in res["commands"])
        print(f"command-line start-up, wall seconds over {repeats} fresh processes each "
              f"(load average {res['load_before'][0]:.2f} before, {res['load_after'][0]:.2f} "
              f"after, {res['cores']} cores)")
        print(f"{'command':<{width}} {'median s':>9} {'max s':>7} {'exit':>5}")
        for r in res["commands"]:
            print(f"{r['command']:<{width}} {r['median_s']:>9.3f} {r['max_s']:>7.3f} "
                  f"{r['exit']:>5d}")
    return res
