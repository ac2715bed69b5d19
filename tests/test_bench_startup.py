"""`rotorfdi bench startup` runs and reports (a report, not a timing assertion: docs/design.md
"Speed"; the guard that can fail is tests/test_layering.py)."""

from __future__ import annotations

import sys

import pytest

from benchmarks import startup
from host.cli import command_names


def test_every_subcommand_help_and_an_argument_error_are_measured():
    labels = [" ".join(argv[1:]) for argv, _ in startup.commands()]
    assert labels[:2] == ["-m host.cli --help", "--help"]
    assert set(labels[2:-1]) == {f"{name} --help" for name in command_names()}
    assert startup.commands()[-1][1] == 2 and labels[-1] == "run"


def test_the_suite_runs_fresh_processes_and_reports(capsys):
    cmds = [c for c in startup.commands() if c[0][-1] in ("--help", "run")][:1] + \
        [startup.commands()[-1]]
    res = startup.main(repeats=2, cmds=cmds)
    rows = res["commands"]
    assert [r["exit"] for r in rows] == [0, 2] and all(r["repeats"] == 2 for r in rows)
    assert all(0 < r["median_s"] <= r["max_s"] for r in rows)
    assert len(res["load_before"]) == 3 and len(res["load_after"]) == 3
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("command-line start-up") and "load average" in out[0]
    assert len(out) == 2 + len(rows) and out[-1].split()[-1] == "2"


def test_a_command_that_exits_otherwise_stops_the_suite():
    with pytest.raises(RuntimeError, match="exit 3, expected 0"):
        startup.measure(1, [([sys.executable, "-c", "raise SystemExit(3)"], 0)])
