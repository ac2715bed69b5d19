"""``rotorfdi run``: JSON summary, the JSON-lines log, --check, bad tables and usage errors;
on a trained kit (8 s simulated recordings, a quick ``train``): per-window class, margin and
named scores, recordings one after the other, verdict lines, the events explained, timelines.

The kit's two 16 s test recordings are crafted from simulations so that a verdict has
something to count: ``mixed.csv`` is 6 s of normal running then 10 s of looseness (the first
window and the majority differ, the alarm comes late); ``gap.csv`` is an imbalance whose
keyphasor is replaced by exact 1500 rpm pulses (a closed-form speed, 60 / 0.04 s) with none
from 9 s to 10.5 s (undecided windows, no speed there).
"""

import contextlib
import io
import json
import re
from collections import Counter
from dataclasses import replace
from pathlib import Path

import matplotlib.figure
import matplotlib.image
import numpy as np
import pytest

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.loader import load_file
from firmware_model.tables import FeatureSelection, InputScaling
from host import cli
from host.cli.cmd_run import EVENTS
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import Recording, write_recording
from host.sim import simulate

LABELS = ("normal", "imbalance")


def _tables(path, fmt="c3x"):
    cfg = default_config(window=32)
    idx = (0, 8)
    rng = np.random.default_rng(1)
    cons = rng.normal(size=(2, 2, 3))
    mask = np.ones((2, 2, 2), dtype=bool)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=cons, term_mask=mask, labels=LABELS)
    sel = FeatureSelection(idx, tuple(feature_names("ct")[i] for i in idx))
    image = export_tables(net, config=replace(cfg, alarm_latch=2), selection=sel,
                          scaling=InputScaling(np.array([150.0, 0.2]), np.array([0.1, 10.0])),
                          number_format=fmt)
    path.write_bytes(image)
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    recs = []
    for i, cond in enumerate(("normal", "imbalance")):
        recs.append(write_recording(simulate("rotor-kit", cond, seconds=1.0, seed=i),
                                    d / f"{cond}.csv"))
    return d, _tables(d / "tables.bin"), recs


def _run(argv, capsys):
    code = cli.main(["run", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_json_summary_has_the_issue_fields(files, capsys):
    d, tables, recs = files
    code, out, _ = _run(["--tables", str(tables), *map(str, recs), "--settle", "0.5",
                         "--json", "--check", "--out", str(d / "log.jsonl")], capsys)
    assert code == 0
    s = json.loads(out)
    assert s["windows"] == 2 * 3 and len(s["decisions"]) == 6
    assert {"t", "class", "scores", "margin", "rpm"} <= set(s["decisions"][0])
    assert s["classes"] == list(LABELS)
    assert {"isr_worst", "isr_mean", "budget", "load_percent", "per_kernel"} <= set(s["cycles"])
    assert s["cycles"]["budget"] == 150_000 and s["overruns"] == 0
    assert {"ram0_words", "ram1_words", "external_words"} <= set(s["memory"])
    assert 0.0 <= s["agreement_with_float64"] <= 1.0
    lines = (d / "log.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[0])["recording"] == str(recs[0])
    assert json.loads(lines[0])["classes"] == list(LABELS)
    assert not (d / "log.jsonl.part").exists()


def test_text_report_and_pushed_rate(files, capsys):
    _, tables, recs = files
    code, out, _ = _run(["--tables", str(tables), str(recs[0]), "--settle", "0.5",
                         "--format", "float64", "--rate", "20000", "--clock", "40"], capsys)
    assert code == 0
    assert "budget 1000 cycles" in out and "overruns 0" not in out
    assert "chain" in out and "memory words: RAM0" in out
    assert "DEGRADED *: timing_study" in out      # 200 Hz samples replayed at 20 kHz: said so


def test_the_iss_engine_takes_the_recording_through_the_image(files, capsys):
    """--engine iss: the tapes' programs on the ISS, and the recording once more through the
    interrupt-driven image, its host-link records against the run's (JSON and text)."""
    _, tables, recs = files
    argv = ["--tables", str(tables), str(recs[0]), "--settle", "0.5", "--engine", "iss"]
    code, out, _ = _run([*argv, "--json"], capsys)
    assert code == 0
    im = json.loads(out)["cycles_iss"]["image"]
    assert im["streams"] == 1 and im["records"] == 3 and im["records_equal_given_latches"]
    assert im["tint0_missed"] == 0 and 0 < im["isr_worst_percent"] < 100
    code, out, _ = _run(argv, capsys)
    assert code == 0 and "the interrupt-driven image: 3 host-link records equal" in out


def test_bad_tables_exit_1_with_one_line(files, capsys):
    d, tables, recs = files
    bad = d / "bad.bin"
    raw = bytearray(tables.read_bytes())
    raw[20] ^= 0x01
    bad.write_bytes(bytes(raw))
    code, out, err = _run(["--tables", str(bad), str(recs[0])], capsys)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and str(bad) in err


def test_usage_error_exit_2(files, capsys):
    _, tables, recs = files
    code, _, err = _run(["--tables", str(tables), str(recs[0]), "--wait-states", "9"], capsys)
    assert code == 2 and "wait-states" in err


# ---- a trained kit -----------------------------------------------------------------------------

PERIOD_S = 0.04                      # the crafted keyphasor: 1500 rpm exactly
GAP_S = (9.0, 10.5)                  # no pulse in between


def build_kit(d: Path) -> dict:
    """Simulate and train through the CLI, write the two crafted test recordings."""
    train = d / "train"
    train.mkdir()
    for cond, seed in (("normal", 1), ("imbalance", 2), ("looseness", 3)):
        assert cli.main(["simulate", "--rig", "rotor-kit", "--condition", cond, "--seconds", "8",
                         "--seed", str(seed), "--out", str(train / f"{cond}.csv")]) == 0
    tables = d / "kit.rfdi"
    assert cli.main(["train", str(train), "--model", "ct", "--format", "c3x", "--out",
                     str(tables), "--epochs", "3"]) == 0
    first = simulate("rotor-kit", "normal", seconds=6.0, seed=11)
    then = simulate("rotor-kit", "looseness", seconds=10.0, seed=12)
    mixed = Recording(0.0, first.fs, np.r_[first.y1, then.y1], np.r_[first.y2, then.y2],
                      np.r_[first.keyphasor, then.keyphasor + 6.0],
                      {**first.metadata, "condition": "normal"})
    imb = simulate("rotor-kit", "imbalance", seconds=16.0, seed=13)
    kp = np.arange(0.01, 16.0, PERIOD_S)
    gap = Recording(0.0, imb.fs, imb.y1, imb.y2, kp[(kp < GAP_S[0]) | (kp > GAP_S[1])],
                    imb.metadata)
    recs = [write_recording(mixed, d / "mixed.csv"), write_recording(gap, d / "gap.csv")]
    return {"tables": tables, "recs": recs, "gap_pulses": gap.keyphasor,
            "classes": list(load_file(tables).network.labels)}


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    return build_kit(tmp_path_factory.mktemp("kit"))


class SavedFigures:
    """Figure.savefig spied on: (axes, suptitle) of every figure written."""

    def __init__(self, monkeypatch) -> None:
        self.seen = []
        real = matplotlib.figure.Figure.savefig

        def spy(fig, *a, **k):
            self.seen.append((len(fig.axes), fig._suptitle.get_text() if fig._suptitle else ""))
            return real(fig, *a, **k)
        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)


@pytest.fixture(scope="module")
def ran(kit, tmp_path_factory):
    """The kit's recordings run once as text (with --out and --plot), once as --json."""
    d = tmp_path_factory.mktemp("ran")
    mp = pytest.MonkeyPatch()
    figs = SavedFigures(mp)
    argv = ["run", "--tables", str(kit["tables"]), *map(str, kit["recs"])]
    try:
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            assert cli.main(argv + ["--out", str(d / "log.jsonl"), "--plot",
                                    str(d / "plots")]) == 0
        js = io.StringIO()
        with contextlib.redirect_stdout(js):
            assert cli.main(argv + ["--json"]) == 0
    finally:
        mp.undo()
    return {"text": text.getvalue(), "json": json.loads(js.getvalue()), "dir": d,
            "figures": figs.seen}


WINDOW_RE = re.compile(r"^(\S+)  window +(\d+)  t= *([\d.]+) s  (\S+)(.*?)(  ALARM)?$")
VERDICT_RE = re.compile(
    r"^verdict (\S+): (\S+) in (\d+) of (\d+) decided windows \(([\d.]+) %(?:; (.*))?\), "
    r"(\d+) undecided, (?:no alarm|(\d+) alarms?, first at ([\d.]+) s)$")


def blocks(text: str) -> dict:
    """{recording: (window lines parsed, verdict line parsed)} in the order printed; each
    recording's lines are one block closed by its verdict."""
    out, name = {}, None
    for line in text.splitlines():
        if (m := WINDOW_RE.match(line)):
            if m[1] != name:
                assert m[1] not in out, "a recording's windows must be one block"
                name = m[1]
                out[name] = ([], None)
            out[name][0].append(m)
        elif (m := VERDICT_RE.match(line)):
            assert m[1] == name, "a verdict line must close its recording's block"
            out[name] = (out[name][0], m)
    return out


def test_recordings_one_after_the_other_with_their_verdicts(kit, ran):
    got = blocks(ran["text"])
    assert list(got) == [str(r) for r in kit["recs"]]
    for name, (wins, v) in got.items():
        assert [int(m[2]) for m in wins] == list(range(len(wins))) and len(wins) == 11
        classes = Counter(m[4] for m in wins if m[4] != "undecided")
        alarm = [bool(m[6]) for m in wins]
        rises = sum(a and not b for a, b in zip(alarm, [False] + alarm[:-1]))
        best, n = classes.most_common(1)[0]
        assert v is not None, name
        assert (v[2], int(v[3]), int(v[4])) == (best, n, sum(classes.values()))
        assert float(v[5]) == pytest.approx(100 * n / sum(classes.values()), abs=0.05)  # %.1f
        assert int(v[7]) == sum(m[4] == "undecided" for m in wins)
        others = dict(x.rsplit(" ", 1) for x in v[6].split(", ")) if v[6] else {}
        assert {c: int(k) for c, k in others.items()} == {c: k for c, k in classes.items()
                                                           if c != best}
        if rises:
            first = next(float(m[3]) for m in wins if m[6])
            assert (int(v[8]), float(v[9])) == (rises, first)
        else:
            assert v[8] is None
    mixed, gap = got.values()
    # the crafted recordings make these verdicts non-trivial (else the checks above are weak)
    assert mixed[0][0][4] == "normal" and mixed[1][2] == "looseness"
    assert mixed[1][9] is not None and float(mixed[1][9]) > 6.0
    assert int(gap[1][7]) >= 1


def test_window_lines_name_scores_and_margin(kit, ran):
    """Text: the scores named in class order, the margin best - second of those printed."""
    for wins, _ in blocks(ran["text"]).values():
        for m in wins:
            if m[4] == "undecided":
                assert m[5].startswith(" (keyphasor lost)") and "margin" not in m[5]
                continue
            mm = re.fullmatch(r" +margin ([\d.]+)   scores: (.*)", m[5])
            assert mm, m[0]
            pairs = re.findall(r"(\S+) (-?[\d.]+)", mm[2])
            assert [c for c, _ in pairs] == kit["classes"]
            v = np.array([float(x) for _, x in pairs])
            top2 = np.sort(v)[::-1][:2]
            # three numbers each rounded to 0.0005 (%.3f): the difference within 0.0015
            assert float(mm[1]) == pytest.approx(top2[0] - top2[1], abs=1.5e-3)
            assert m[4] == kit["classes"][int(np.argmax(v))]


def test_json_margin_classes_speed_and_verdicts(kit, ran):
    s = ran["json"]
    assert s["classes"] == kit["classes"]
    names = [str(r) for r in kit["recs"]]
    assert [d["recording"] for d in s["decisions"]] == sorted(
        [d["recording"] for d in s["decisions"]], key=names.index)      # grouped, in order
    for d in s["decisions"]:
        if d["class"] == "undecided":
            assert d["margin"] is None
            continue
        v = np.asarray(d["scores"])
        part = np.partition(v, -2)
        assert d["margin"] == part[-1] - part[-2]      # the same two doubles subtracted: exact
        assert d["class"] == s["classes"][int(np.argmax(v))]
    for name in names:
        mine = [d for d in s["decisions"] if d["recording"] == name]
        decided = Counter(d["class"] for d in mine if d["class"] != "undecided")
        v = s["verdicts"][name]
        assert v["majority"] == decided.most_common(1)[0][0]
        assert v["decided"] == sum(decided.values()) and v["counts"] == dict(decided)
        assert v["share"] == decided[v["majority"]] / sum(decided.values())
        assert v["undecided"] == len(mine) - sum(decided.values())
        assert v["first_alarm_s"] == next((d["t"] for d in mine if d["alarm"]), None)
    # speed: the crafted keyphasor is 1500 rpm exactly (rounded to 1e-6 rpm in the output);
    # a window without two pulses has none, and those windows are the undecided ones
    gap = [d for d in s["decisions"] if d["recording"] == names[1]]
    for d in gap:
        inside = np.count_nonzero((kit["gap_pulses"] > d["t"] - 1.2)
                                  & (kit["gap_pulses"] <= d["t"]))
        if inside >= 2:
            assert d["rpm"] == pytest.approx(60.0 / PERIOD_S, abs=2e-6)
        else:
            assert d["rpm"] is None
    assert any(d["rpm"] is None for d in gap)
    assert {d["t"] for d in gap if d["rpm"] is None} <= \
        {d["t"] for d in gap if d["class"] == "undecided"}


def test_events_are_explained(ran):
    events = {k: v for k, v in ran["json"]["events"].items() if v}
    assert "underflow" in events            # c3x on a normal run: the case the line explains
    for k, v in events.items():
        assert f"\n  {k} {v}: {EVENTS[k]}\n" in ran["text"]
    assert "flushed to zero" in EVENTS["underflow"]


def test_plot_writes_a_timeline_per_recording(kit, ran):
    pngs = sorted((ran["dir"] / "plots").glob("*.png"))
    assert [p.name for p in pngs] == ["timeline_gap.png", "timeline_mixed.png"]
    assert ran["figures"] and len(ran["figures"]) == 2
    verdicts = {m[1]: m[0] for _, m in blocks(ran["text"]).values()}
    for (axes, title), rec in zip(ran["figures"], kit["recs"]):
        assert axes == 4                    # class strip, scores, alarm, speed
        name, line = title.split("\n", 1)
        assert name == str(rec)
        assert " ".join(line.split("\n")) == verdicts[str(rec)].replace(f" {rec}:", ":", 1)
    for p in pngs:
        img = matplotlib.image.imread(p)
        assert img.shape[0] > 500 and img.shape[1] > 800 and float(np.std(img)) > 0.05
        assert p.stat().st_size < 200_000   # small enough to keep
