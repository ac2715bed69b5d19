"""``rotorfdi fleet`` on a 2-worker Dask LocalCluster (processes): a synthetic archive of 24
short simulated recordings (four seeds of the six conditions), one with degraded inputs (samples
declared clipped at acquisition, a keyphasor dropout) and three bad files (a truncated CSV, a
500 Hz recording, a file that is no recording).

Oracles, none of them the fleet's code: ``rotorfdi run --out --json`` on each recording alone
(the log lines, the worst sample period, overruns, events and the error message of a bad
file), the verdict counted here from the log lines, and the baseline-tables change computed
from the two logs.  The chunked reader (host.recording.read_chunks) and the chunked stream
(host.fleet.replay) are held against read_recording and the whole run.
"""

import contextlib
import csv
import io
import json
import shutil
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from firmware_model.target import TargetConfig
from host import cli
from host.errors import RecordingError
from host.features import default_config
from host.fleet import Job, replay
from host.recording import read_chunks, read_recording, write_recording
from host.sim import simulate
from host.train import export, train

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")
SECONDS = 4.0


def _main(argv):
    """(exit code, stdout, stderr) of ``rotorfdi ARGV`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    recs = [simulate("rotor-kit", c, seconds=4.0, seed=8) for c in CONDITIONS]
    cfg = default_config("ct", window=100)
    (d / "t.rfdi").write_bytes(export(train(recs, cfg, seed=0, epochs=2), "c3x"))
    # the baseline learnt every condition under the next one's name: verdicts must change
    wrong = [replace(r, metadata={**r.metadata, "condition": CONDITIONS[(i + 1) % 6]})
             for i, r in enumerate(recs)]
    (d / "t0.rfdi").write_bytes(export(train(wrong, cfg, seed=0, epochs=2), "c3x"))
    arch = d / "archive"
    arch.mkdir()
    good = [write_recording(simulate("rotor-kit", c, seconds=SECONDS, seed=30 + s, restart=1),
                            arch / f"{c}_s{s}.csv") for c in CONDITIONS for s in range(4)]
    rec = simulate("rotor-kit", "imbalance", seconds=SECONDS, seed=40, restart=1)
    kp = np.asarray(rec.keyphasor)
    good.append(write_recording(
        replace(rec, keyphasor=kp[(kp < 2.6) | (kp > 3.3)],
                metadata={**rec.metadata, "adc_clipped_y1": "7"}), arch / "degraded.csv"))
    text = good[0].read_bytes()
    (arch / "zz_truncated.csv").write_bytes(text[:len(text) // 2])
    write_recording(simulate("rotor-kit", "normal", seconds=2.0, seed=5, fs=500.0),
                    arch / "zz_500hz.csv")
    (arch / "zz_notes.csv").write_text("machine,comment\npump 3,bearing noisy\n")
    bad = sorted(arch.glob("zz_*.csv"))
    return {"dir": d, "tables": d / "t.rfdi", "baseline": d / "t0.rfdi", "arch": arch,
            "good": good, "bad": bad}


def _fleet_argv(archive, out):
    return ["fleet", "--tables", str(archive["tables"]), str(archive["arch"]),
            "--baseline-tables", str(archive["baseline"]), "--workers", "2",
            "--out", str(out), "--json"]


@pytest.fixture(scope="module")
def fleet(archive):
    out = archive["dir"] / "out"
    code, stdout, stderr = _main(_fleet_argv(archive, out))
    return {"out": out, "code": code, "json": json.loads(stdout), "stderr": stderr}


@pytest.fixture(scope="module")
def alone(archive):
    """``rotorfdi run --out --json`` on each recording by itself, with each tables image."""
    d = archive["dir"] / "alone"
    d.mkdir()
    got = {}
    for which in ("tables", "baseline"):
        for path in archive["good"]:
            log = d / f"{which}_{path.stem}.jsonl"
            code, stdout, _ = _main(["run", "--tables", str(archive[which]), str(path),
                                     "--out", str(log), "--json"])
            assert code == 0
            got[which, str(path)] = {"log": log.read_text(), "json": json.loads(stdout)}
    for path in archive["bad"]:
        code, _, stderr = _main(["run", "--tables", str(archive["tables"]), str(path)])
        assert code == 1
        got["error", str(path)] = stderr.strip().removeprefix("rotorfdi run: error: ")
    return got


def _majority(lines):
    """The majority class of a log's decided windows, ties to the tables' class order."""
    rows = [json.loads(x) for x in lines.splitlines()]
    count = Counter(r["class"] for r in rows if r["class"] != "undecided")
    order = rows[0]["classes"]
    return min(count, key=lambda c: (-count[c], order.index(c))) if count else None


def _alarms(lines):
    """(alarm rising edges, time of the first) counted from the log lines."""
    n, first, before = 0, None, False
    for r in map(json.loads, lines.splitlines()):
        if r["alarm"] and not before:
            n += 1
            first = r["t"] if first is None else first
        before = r["alarm"]
    return n, first


def test_summary_complete_and_equal_to_run_alone(archive, fleet, alone):
    rows = {r["recording"]: r for r in fleet["json"]["recordings"]}
    assert set(rows) == {str(p) for p in archive["good"] + archive["bad"]}
    with open(fleet["out"] / "summary.csv", newline="") as fh:
        table = {r["recording"]: r for r in csv.DictReader(fh)}
    assert set(table) == set(rows)
    for path in map(str, archive["good"]):
        row, want = rows[path], alone["tables", path]
        log = (fleet["out"] / "logs" / Path(path).with_suffix(".jsonl").name).read_text()
        assert log == want["log"]                          # the same lines, byte for byte
        assert row["status"] == "ok" and table[path]["status"] == "ok"
        assert row["verdict"] == _majority(want["log"]) == table[path]["verdict"]
        assert (row["alarms"], row["first_alarm_s"]) == _alarms(want["log"])
        run = want["json"]
        assert row["worst_cycles"] == run["cycles"]["isr_worst"] \
            == int(table[path]["worst_cycles"])
        assert row["overruns"] == run["overruns"] == int(table[path]["overruns"])
        assert {k: v for k, v in row["events"].items() if v} \
            == {k: v for k, v in run["events"].items() if v}
        assert row["windows"] == run["windows"]
        assert row["rss_peak_mb"] > 0
        assert row["input_flags"] == run["input_flags"]
        assert table[path]["input_flags"] == ";".join(
            f"{k}={v}" for k, v in sorted(Counter(f["flag"] for f in run["input_flags"]).items()))
    degraded = rows[str(archive["good"][-1])]
    assert {f["flag"] for f in degraded["input_flags"]} == {"adc_clipped_at_acquisition",
                                                            "keyphasor_lost"}
    assert fleet["json"]["totals"]["flagged"] == 1


def test_failures_listed_with_their_error_and_the_rest_ran(archive, fleet, alone):
    failed = {f["recording"]: f["error"] for f in fleet["json"]["failed"]}
    assert failed == {str(p): alone["error", str(p)] for p in archive["bad"]}
    assert "truncated" in failed[str(archive["arch"] / "zz_truncated.csv")]
    assert "500 Hz" in failed[str(archive["arch"] / "zz_500hz.csv")]
    assert "not a rotorfdi-recording" in failed[str(archive["arch"] / "zz_notes.csv")]
    assert fleet["json"]["totals"]["ok"] == len(archive["good"])
    assert fleet["code"] == 1
    assert fleet["stderr"].strip().splitlines() == [
        f"rotorfdi fleet: error: 3 of 28 recordings failed (listed in "
        f"{fleet['out'] / 'summary.csv'})"]


def test_baseline_verdict_changes_listed(archive, fleet, alone):
    want = {}
    for path in map(str, archive["good"]):
        new, old = (_majority(alone[w, path]["log"]) for w in ("tables", "baseline"))
        if new != old:
            want[path] = (new, old)
    assert want                                            # the baseline's names are wrong
    got = {c["recording"]: (c["verdict"], c["baseline_verdict"])
           for c in fleet["json"]["changed"]}
    assert got == want
    for path in map(str, archive["good"]):
        base = (fleet["out"] / "baseline" / Path(path).with_suffix(".jsonl").name).read_text()
        assert base == alone["baseline", path]["log"]


def test_resume_reruns_only_what_is_missing(archive, fleet):
    out = archive["dir"] / "resumed"
    shutil.copytree(fleet["out"], out)
    lost = Path(archive["good"][5]).with_suffix(".jsonl").name
    kept = out / "logs" / lost
    whole = kept.read_text()
    kept.unlink()
    files = sorted(p for p in out.rglob("*.json*")
                   if not p.name.startswith("summary") and p.suffix != ".part")
    stamp = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in files}
    code, stdout, _ = _main(_fleet_argv(archive, out)[:-1] + ["--resume", "--json"])
    assert code == 1                                       # the bad files still fail
    assert kept.read_text() == whole
    rewritten = {p.relative_to(out).as_posix() for p in files
                 if (p.stat().st_ino, p.stat().st_mtime_ns) != stamp[p]}
    rerun = {f"results/{Path(p).stem}.json" for p in map(str, archive["bad"])} | \
        {f"results/baseline/{Path(p).stem}.json" for p in map(str, archive["bad"])}
    assert rewritten == rerun | {f"results/{Path(lost).stem}.json"}
    volatile = ("wall_s", "rss_start_mb", "rss_first_chunk_mb", "rss_peak_mb",
                "worker_peak_mb")                           # the rerun's own measurements
    strip = lambda rows: [{k: v for k, v in r.items() if k not in volatile}  # noqa: E731
                          for r in rows]
    assert strip(json.loads(stdout)["recordings"]) == strip(fleet["json"]["recordings"])


def test_read_chunks_equal_read_recording_and_name_the_line(archive, tmp_path):
    path = archive["good"][1]
    whole = read_recording(path)
    for n in (1, 137, whole.n - 1, whole.n, whole.n + 5):
        parts = list(read_chunks(path, n))
        assert [p.n for p in parts[:-1]] == [n] * (len(parts) - 1)
        for name in ("y1", "y2", "keyphasor"):
            assert np.array_equal(np.concatenate([getattr(p, name) for p in parts]),
                                  getattr(whole, name))
        # chunk k starts at sample k * n of the file's time base (exact to the 9 decimals
        # the file's times are written with)
        assert all(abs(p.t0 - (whole.t0 + i * n / whole.fs)) < 1e-9
                   for i, p in enumerate(parts))
    lines = path.read_text().splitlines(keepends=True)
    bad = tmp_path / "gap.csv"
    bad.write_text("".join(lines[:400] + lines[401:]))     # a sample missing deep in the file
    with pytest.raises(RecordingError) as want:
        read_recording(bad)
    with pytest.raises(RecordingError) as got:
        list(read_chunks(bad, 64))
    assert str(got.value) == str(want.value) and want.value.line == 401


def test_chunked_stream_gives_the_run_decisions(archive, alone, tmp_path):
    """Chunks of 137 samples (not a multiple of the 100-sample window): the log of the whole
    run, scores included, line for line (the timer latch is exact integers, so a chunk's own
    t0 latches every pulse on the tick the whole recording does)."""
    image = archive["tables"].read_bytes()
    for path in map(str, archive["good"][::5] + archive["good"][-1:]):
        log = tmp_path / "chunked.jsonl"
        row = replay(Job(path, str(log), image, TargetConfig(), 137))
        assert row["status"] == "ok"
        assert log.read_text() == alone["tables", path]["log"]
        assert row["input_flags"] == alone["tables", path]["json"]["input_flags"]
