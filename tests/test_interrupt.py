"""`rotorfdi run --out LOG.jsonl` stopped mid-run by SIGINT or SIGTERM keeps what it produced.

The run is a real subprocess on a 120 s recording stepped by the counting engine (slow enough
that the signal always lands mid-replay, even when the machine is fast: the run stays busy for
many seconds after the third window; the compiled engine would finish it in a fraction of a
second); once its ``LOG.jsonl.part`` holds a few windows the test signals it.  Asserted: a
non-zero exit (130 / 143), every line of the part file complete and valid JSON, no LOG.jsonl
(the run was not whole), and one stderr line saying how far the run got, whose window count
matches the part file.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from host.recording import write_recording
from host.sim import simulate

CORPUS = Path(__file__).parent / "data" / "bad"


@pytest.fixture(scope="module")
def long_recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("interrupt") / "long.csv"
    return write_recording(simulate("rotor-kit", "imbalance", seconds=120.0, seed=4), path)


def _lines_in(path: Path) -> int:
    return path.read_text(encoding="utf-8").count("\n") if path.exists() else 0


@pytest.mark.parametrize("sig, code, name", [(signal.SIGINT, 130, "SIGINT"),
                                             (signal.SIGTERM, 143, "SIGTERM")])
def test_a_signal_mid_run_leaves_a_valid_part_log(long_recording, tmp_path, sig, code, name):
    log = tmp_path / "log.jsonl"
    part = tmp_path / "log.jsonl.part"
    # SIGINT as a user's shell delivers it: a runner started in the background of a
    # non-interactive shell passes SIGINT on ignored, and Python then never raises
    # KeyboardInterrupt (the run finished with exit 0 in such a CI run)
    proc = subprocess.Popen(
        [sys.executable, "-m", "host.cli", "run", "--tables", str(CORPUS / "good_tables.bin"),
         str(long_recording), "--format", "float64", "--engine", "counting", "--settle", "0.25",
         "--out", str(log),
         "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 90
    while _lines_in(part) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    assert _lines_in(part) >= 3, "no three windows in 90 s: the signal would miss the replay"
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code
    assert out == "" and not log.exists()
    lines = part.read_text(encoding="utf-8").split("\n")
    assert lines[-1] == ""                       # the last line is complete
    records = [json.loads(line) for line in lines[:-1]]
    assert len(records) >= 3 and [r["window"] for r in records] == list(range(len(records)))
    assert all(r["recording"] == str(long_recording) and r["class"] for r in records)
    said = re.search(rf"interrupted \({name}\) after (\d+) of (\d+) sample periods, (\d+) "
                     rf"windows, kept in (\S+)", err)
    assert said, err
    done, total, windows = map(int, said.groups()[:3])
    assert 0 < done < total == 24000 and said.group(4) == str(part)
    assert len(records) - 1 <= windows <= len(records)
    assert "Traceback" not in err
