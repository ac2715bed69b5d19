"""`rotorfdi bench startup` runs and reports (a report, not a timing assertion: docs/design.md
"Speed"; the guard that can fail is tests/test_layering.py)."""

from __future__ import annotations

import os
import sys

import pytest

from benchmarks import startup
from host.cli import command_names


def test_every_subcommand_help_and_an_argument_error_are_measured():
    cli, cmds = startup.rotorfdi_command(), startup.commands()
    assert cmds[:2] == [([sys.executable, "-m", "host.cli", "--help"], 0), (cli + ["--help"], 0)]
    assert [argv[:len(cli)] for argv, _ in cmds[2:]] == [cli] * (len(cmds) - 2)
    args = [argv[len(cli):] for argv, _ in cmds[2:-1]]
    assert sorted(args) == sorted([name, "--help"] for name in command_names())
    assert cmds[-1] == (cli + ["run"], 2)


def test_the_console_script_beside_the_interpreter_is_found_without_path(tmp_path, monkeypatch):
    """A fresh install run as venv/bin/python, its bin/ not on PATH, still measures rotorfdi:
    a planted venv bin/ (an interpreter path and an executable ``rotorfdi`` beside it)."""
    bin_dir = tmp_path / "venv" / "bin"
    bin_dir.mkdir(parents=True)
    beside = bin_dir / "rotorfdi"
    beside.write_text("#!/bin/sh\n")
    beside.chmod(0o755)
    monkeypatch.setattr(sys, "executable", str(bin_dir / "python"))
    monkeypatch.setenv("PATH", os.defpath)
    assert startup.rotorfdi_command() == [str(beside)]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "rotorfdi").write_text("#!/bin/sh\n")
    (elsewhere / "rotorfdi").chmod(0o755)
    monkeypatch.setenv("PATH", str(elsewhere))            # the one beside the interpreter wins
    assert startup.rotorfdi_command() == [str(beside)]


def test_without_a_console_script_it_runs_the_module(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", str(tmp_path))
    assert startup.rotorfdi_command() == [str(tmp_path / "python"), "-m", "host.cli"]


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
