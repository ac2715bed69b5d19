"""Progress bars only on a terminal (host.cli.progress): a pipe or a log file gets no bar."""

from __future__ import annotations

import io
import subprocess
import sys

from host.cli import progress as progress_mod


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _draw(stream, monkeypatch, **options) -> str:
    monkeypatch.setattr(sys, "stderr", stream)
    for _ in progress_mod.progress(range(50), desc="work", mininterval=0, **options):
        pass
    return stream.getvalue()


def test_a_terminal_gets_the_bar(monkeypatch):
    drawn = _draw(_Terminal(), monkeypatch)
    assert "\r" in drawn and "50/50" in drawn


def test_a_pipe_or_quiet_gets_nothing(monkeypatch):
    assert _draw(io.StringIO(), monkeypatch) == ""
    assert _draw(_Terminal(), monkeypatch, quiet=True) == ""


def test_piped_stderr_of_a_command_carries_no_carriage_return(tmp_path):
    """A command with bars (simulate --all-conditions, one bar per file), stderr piped."""
    r = subprocess.run([sys.executable, "-m", "host.cli", "simulate", "--rig", "rotor-kit",
                        "--all-conditions", "--restarts", "0", "--seconds", "0.5",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.splitlines()) == 6              # the files were written: bars would be
    assert "\r" not in r.stderr and r.stderr == ""
