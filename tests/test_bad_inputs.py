"""Every entry of the bad-input corpus (tests/data/bad/manifest.json) through the CLI.

``error``: exit 1, nothing on stdout, exactly one stderr line naming the file and the field or
line, and no output file under its final name.  ``degraded``: exit 0 and the documented flags
in the ``--json`` summary.  The good files beside the corpus run clean (no flag), so a flag
seen on a bad file is the damage's.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from host import cli
from host.recording import read_recording

CORPUS = Path(__file__).parent / "data" / "bad"
MANIFEST = json.loads((CORPUS / "manifest.json").read_text(encoding="utf-8"))
RUN = ["run", "--format", "float64", "--settle", "0.25", "--json"]


def _argv(entry, tmp_path):
    return [a.replace("{dir}", str(CORPUS)).replace("{tmp}", str(tmp_path))
            for a in entry["argv"]]


def _messages(err: str) -> list[str]:
    """stderr lines that are not tqdm progress bars."""
    return [line for line in err.replace("\r", "\n").splitlines()
            if line.strip() and "|" not in line]


def _value(summary: dict, path: str):
    for key in path.split("."):
        summary = summary[key]
    return summary


def test_manifest_covers_every_corpus_file():
    named = {e["file"] for e in MANIFEST}
    on_disk = {p.name for p in CORPUS.iterdir() if p.suffix in (".csv", ".bin")}
    assert on_disk - named == {"good.csv", "good_tables.bin"}
    assert {e["expect"] for e in MANIFEST} == {"error", "degraded"}


def test_the_good_files_run_without_flags(capsys):
    code = cli.main(["run", "--tables", str(CORPUS / "good_tables.bin"),
                     str(CORPUS / "good.csv"), *RUN[1:]])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["windows"] > 0 and s["input_flags"] == []
    assert s["events"]["adc_clipped"] == 0 and s["events"]["keyphasor_dropouts"] == 0


@pytest.mark.parametrize("entry", MANIFEST, ids=[e["name"] for e in MANIFEST])
def test_bad_input(entry, tmp_path, capsys):
    code = cli.main(_argv(entry, tmp_path))
    out, err = capsys.readouterr()
    if entry["expect"] == "error":
        lines = _messages(err)
        assert code == 1 and out == ""
        assert len(lines) == 1, lines
        assert str(CORPUS / entry["file"]) in lines[0] and entry["where"] in lines[0], lines[0]
        assert "Traceback" not in err
        for name in entry["outputs"]:
            assert not Path(name.replace("{tmp}", str(tmp_path))).exists()
        return
    assert code == 0, err
    summary = json.loads(out)
    for flag in entry["flags"]:
        value = _value(summary, flag["path"])
        if "min" in flag:
            assert value >= flag["min"], (flag, value)
            continue
        want = {k: v for k, v in flag.items() if k != "path"}
        mine = [f for f in value if f["recording"].endswith(entry["file"])]
        assert any(all(f.get(k) == v for k, v in want.items()) for f in mine), (want, mine)
    for name in entry["outputs"]:
        assert Path(name.replace("{tmp}", str(tmp_path))).exists()


def test_crlf_line_ends_read_as_the_same_recording(tmp_path):
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes((CORPUS / "good.csv").read_bytes().replace(b"\n", b"\r\n"))
    a, b = read_recording(CORPUS / "good.csv"), read_recording(crlf)
    assert a.y1.tobytes() == b.y1.tobytes() and a.keyphasor.tobytes() == b.keyphasor.tobytes()


def test_tables_inspect_refuses_the_feature_count_boot_refuses(capsys):
    """One check (loader.pipeline_features) behind both: the same field and the same words."""
    from firmware_model.loader import load_tables, pipeline_features
    from firmware_model.program import boot

    path = CORPUS / "tab_n_features.bin"
    image = path.read_bytes()
    config = load_tables(image).config
    assert config.n_features == 40 != pipeline_features(config) == 34      # DT's count on CT
    status = boot(image, path=str(path))
    assert not status.loaded
    code = cli.main(["tables", "inspect", str(path)])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert _messages(err) == [f"rotorfdi tables: error: {status.reason}"]
