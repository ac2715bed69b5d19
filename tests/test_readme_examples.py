"""README's "Your own data" walkthrough, run as written.

Every `rotorfdi ...` line of the code block that follows README's "Your own data" paragraph is
run verbatim (shlex-split, through host.cli.main, in a folder holding the inputs the README
describes): probes.csv (three columns at 5 kHz), my-recordings/ (every condition, simulated),
new-recording.csv.  Each command must exit 0 and leave the files it names; the run's log and
the report read back must give the same verdict.
"""

import json
import shlex
from pathlib import Path

import numpy as np
import pytest

from host.cli import main

README = Path(__file__).parents[1] / "README.md"


def _walkthrough() -> list[list[str]]:
    text = README.read_text(encoding="utf-8")
    block = text[text.index("Your own data"):]
    block = block[block.index("```sh\n") + 6:]
    block = block[:block.index("```")]
    return [shlex.split(line)[1:] for line in block.splitlines() if line.startswith("rotorfdi ")]


def _probes_csv(path, fs=5000.0, seconds=4.0, rev_hz=25.0):
    t = np.arange(0, seconds, 1 / fs)
    np.savetxt(path, np.c_[20 * np.cos(2 * np.pi * rev_hz * t), 10 * np.sin(2 * np.pi * rev_hz * t),
                           ((t * rev_hz) % 1 < 0.1) * 5.0], delimiter=",")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    _probes_csv(d / "probes.csv")
    assert main(["simulate", "--rig", "rotor-kit", "--all-conditions", "--restarts", "0",
                 "--seconds", "8", "--seed", "7", "--out", str(d / "my-recordings")]) == 0
    assert main(["simulate", "--rig", "rotor-kit", "--condition", "looseness", "--seconds", "8",
                 "--seed", "8", "--out", str(d / "new-recording.csv")]) == 0
    return d


def test_readme_walkthrough_names_the_commands_it_shows():
    cmds = [argv[0] for argv in _walkthrough()]
    assert cmds == ["import", "train", "run", "report"], cmds


def test_readme_walkthrough_runs_as_written(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    outputs = {}
    for argv in _walkthrough():
        capsys.readouterr()
        assert main(argv) == 0, argv
        outputs[argv[0]] = capsys.readouterr().out
    assert (folder / "normal.csv").is_file() and (folder / "plant.rfdi").is_file()
    assert (folder / "report").is_dir() and any((folder / "report").iterdir())
    assert sorted(p.suffix for p in (folder / "timelines").iterdir()) == [".png"]
    log = [json.loads(line) for line in (folder / "diagnosis.jsonl").read_text().splitlines()]
    assert log, "the run wrote an empty log"
    verdict_lines = [ln for ln in outputs["run"].splitlines() if ln.startswith("verdict ")]
    assert len(verdict_lines) == 1
    assert verdict_lines[0] in outputs["report"].splitlines()
