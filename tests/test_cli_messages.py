"""Small command-line findings, run as a user runs them (host.cli.main, or a fresh process).

``--debug`` after the subcommand, every bench suite in ``bench --help``, the kernels table's
title and units, the missing-tables error naming the file, ``import csv`` blaming only the
option that is missing.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from host import cli
from host.cli.cmd_bench import SUITES


def _errors(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.strip()]


@pytest.mark.parametrize("given, missing", [
    (["--map", "y1=1,y2=2"], "--fs-in"),
    (["--fs-in", "100"], "--map"),
    ([], "--fs-in and --map"),
])
def test_import_csv_blames_only_the_missing_option(tmp_path, capsys, given, missing):
    src = tmp_path / "probe.csv"
    src.write_text("1,2\n3,4\n")
    code = cli.main(["import", "csv", str(src), "--out", str(tmp_path / "r.csv"), *given])
    err = _errors(capsys.readouterr().err)
    assert code == 1
    assert err == [f"rotorfdi import: error: {src}: the csv layout needs {missing}"]
    assert not (tmp_path / "r.csv").exists()


def _rotorfdi(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "host.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_traceback_before_or_after_the_subcommand(tmp_path, where):
    argv = ["run", "--tables", "missing.rfdi", "missing.csv"]
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    r = _rotorfdi(*argv, cwd=tmp_path)
    assert r.returncode != 0
    assert "Traceback" in r.stderr and "FileNotFoundError" in r.stderr, r.stderr


def test_without_debug_the_same_error_is_one_line(tmp_path):
    r = _rotorfdi("run", "--tables", "missing.rfdi", "missing.csv", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert _errors(r.stderr) == ["rotorfdi run: error: missing.rfdi: No such file or directory"]


@pytest.mark.parametrize("argv", [
    ["run", "--tables", "missing.rfdi", "rec.csv"],
    ["evaluate", "--tables", "missing.rfdi", "rec.csv"],
    ["tables", "inspect", "missing.rfdi"],
])
def test_a_missing_tables_file_is_named_first(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rec.csv").write_text("# rotorfdi-recording: 1\n")
    code = cli.main(argv)
    assert code == 1
    assert _errors(capsys.readouterr().err) == [
        f"rotorfdi {argv[0]}: error: missing.rfdi: No such file or directory"]


def test_run_without_tables_names_the_option():
    r = _rotorfdi("run", "rec.csv")
    assert r.returncode == 2
    assert _errors(r.stderr)[-1] == ("rotorfdi run: error: the following arguments are "
                                     "required: --tables")


def test_bench_help_lists_every_suite_module():
    """Oracle: the suite modules on disk (benchmarks/*.py with a main), not SUITES itself."""
    from pathlib import Path

    import benchmarks
    folder = Path(benchmarks.__file__).parent
    on_disk = {p.stem for p in folder.glob("*.py")
               if not p.stem.startswith("_") and p.stem != "longrun"}   # longrun runs alone
    assert on_disk <= {m.rsplit(".", 1)[1] for m, _ in SUITES.values()}
    r = _rotorfdi("bench", "--help")
    assert r.returncode == 0
    listed = r.stdout.split("suites:", 1)[1].split("positional arguments:")[0]
    names = {line.split()[0] for line in listed.splitlines() if line.strip()}
    assert names == set(SUITES) and on_disk <= names


def test_bench_kernels_table_has_a_title_and_units(monkeypatch, capsys):
    from benchmarks import kernels
    fake = {"float64": {"samples_per_s": 4000.0, "primitives_per_sample": 900.0,
                        "batch_streams": 64, "batch_samples_per_s": 90000.0},
            "c3x": {"samples_per_s": 100.0, "primitives_per_sample": 900.0,
                    "batch_streams": 64, "batch_samples_per_s": 9000.0,
                    "ratio_to_float64": 0.025}}
    monkeypatch.setattr(kernels, "measure", lambda: fake)      # the table, not the timing
    kernels.main()
    lines = capsys.readouterr().out.splitlines()
    title, header = lines[0], lines[1]
    assert "counting path" in title and "not the chip" in title
    assert "samples/s" in header and "x real time" in header
    c3x = next(line for line in lines if line.startswith("c3x"))
    assert "0.50" in c3x.split()            # 100 samples/s is 0.50 x real time at 200 Hz


@pytest.mark.parametrize("command", ["simulate", "import csv"])
def test_a_missing_output_folder_is_named_not_the_temporary_file(tmp_path, monkeypatch,
                                                                  capsys, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "probe.csv").write_text("1,2\n3,4\n5,6\n7,8\n")
    argv = {"simulate": ["simulate", "--rig", "rotor-kit", "--condition", "normal",
                         "--seconds", "1", "--seed", "5", "--out", "sp/paper"],
            "import csv": ["import", "csv", "probe.csv", "--map", "y1=1,y2=2", "--fs-in",
                           "100", "--out", "sp/paper"]}[command]
    code = cli.main(argv)
    assert code == 1
    assert _errors(capsys.readouterr().err) == [
        f"rotorfdi {argv[0]}: error: sp: no such folder (for sp/paper)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["probe.csv"]


def test_an_output_that_is_a_folder_is_named_not_the_temporary_file(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rec").mkdir()
    code = cli.main(["simulate", "--rig", "rotor-kit", "--condition", "normal", "--seconds", "1",
                     "--out", "rec"])
    assert code == 1
    assert _errors(capsys.readouterr().err) == ["rotorfdi simulate: error: rec: Is a directory"]
    assert list((tmp_path / "rec").iterdir()) == []
