"""``rotorfdi report LOG.jsonl``: the verdicts and timelines of a saved ``run --out`` log are
the run's own (the same lines, byte-identical PNGs), a partial log reads, a bad log is one line.

The kit (tables and recordings) is test_cmd_run's: 8 s simulations trained through the CLI and
two crafted 16 s test recordings.
"""

import contextlib
import io
import json
from collections import Counter

import pytest
from test_cmd_run import build_kit

from host import cli


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """The kit and its folder."""
    d = tmp_path_factory.mktemp("logged")
    return build_kit(d), d


def _main(argv, capsys):
    code = cli.main(argv)
    got = capsys.readouterr()
    return code, got.out, got.err


@pytest.fixture(scope="module")
def run_output(logged):
    """The kit run once with --out and --plot; its text output."""
    kit, d = logged
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert cli.main(["run", "--tables", str(kit["tables"]), *map(str, kit["recs"]), "--out",
                         str(d / "log.jsonl"), "--plot", str(d / "run_plots")]) == 0
    return text.getvalue()


def test_report_prints_the_run_verdicts_and_draws_the_same_plots(logged, run_output, capsys):
    _, d = logged
    code, out, err = _main(["report", str(d / "log.jsonl"), "--plot", str(d / "rep")], capsys)
    assert code == 0 and err == ""
    want = [line for line in run_output.splitlines() if line.startswith("verdict ")]
    assert len(want) == 2
    assert [line for line in out.splitlines() if line.startswith("verdict ")] == want
    ran = sorted((d / "run_plots").glob("*.png"))
    rep = sorted((d / "rep").glob("*.png"))
    assert [p.name for p in rep] == [p.name for p in ran] == ["timeline_gap.png",
                                                              "timeline_mixed.png"]
    for a, b in zip(ran, rep):
        assert a.read_bytes() == b.read_bytes()        # the same records drawn the same way


def test_report_json_verdicts_count_the_log(logged, run_output, capsys):
    _, d = logged
    code, out, _ = _main(["report", str(d / "log.jsonl"), "--json"], capsys)
    assert code == 0
    s = json.loads(out)
    lines = [json.loads(x) for x in (d / "log.jsonl").read_text().splitlines()]
    assert s["classes"] == lines[0]["classes"] and s["plots"] == []
    for name, v in s["verdicts"].items():
        mine = [w for w in lines if w["recording"] == name]
        decided = Counter(w["class"] for w in mine if w["class"] != "undecided")
        assert v["windows"] == len(mine) and v["counts"] == dict(decided)
        assert v["majority"] == decided.most_common(1)[0][0]
        assert v["undecided"] == len(mine) - sum(decided.values())
        assert v["first_alarm_s"] == next((w["t"] for w in mine if w["alarm"]), None)


def test_a_partial_log_reads(logged, run_output, capsys):
    """An interrupted run's part file: the verdicts of the windows it holds."""
    _, d = logged
    lines = (d / "log.jsonl").read_text().splitlines()
    part = d / "cut.jsonl.part"
    part.write_text("\n".join(lines[:7]) + "\n")
    code, out, _ = _main(["report", str(part), "--json"], capsys)
    assert code == 0
    s = json.loads(out)
    first = json.loads(lines[0])["recording"]
    assert sum(v["windows"] for v in s["verdicts"].values()) == 7
    assert s["verdicts"][first]["windows"] == sum(json.loads(x)["recording"] == first
                                                  for x in lines[:7])


@pytest.mark.parametrize("edit, where", [
    (lambda w: w.pop("rpm"), ":2: field 'rpm'"),
    (lambda w: w.update(window="3"), ":2: field 'window'"),
    (lambda w: w.update(scores=w["scores"][:-1]), ":2: field 'scores'"),
    (lambda w: w.update({"class": "wobble"}), ":2: field 'class'"),
])
def test_a_bad_line_is_one_error_line(logged, run_output, capsys, edit, where):
    _, d = logged
    lines = (d / "log.jsonl").read_text().splitlines()
    w = json.loads(lines[1])
    edit(w)
    bad = d / "bad.jsonl"
    bad.write_text("\n".join([lines[0], json.dumps(w), *lines[2:]]) + "\n")
    code, out, err = _main(["report", str(bad)], capsys)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and f"{bad}{where}" in err and "Traceback" not in err


def test_not_a_log(logged, capsys):
    _, d = logged
    for text, where in (("", ": no window records"), ("{'a': 1}\n", ":1: not JSON")):
        bad = d / "notalog.jsonl"
        bad.write_text(text)
        code, out, err = _main(["report", str(bad)], capsys)
        assert code == 1 and out == "" and err.count("\n") == 1 and f"{bad}{where}" in err
