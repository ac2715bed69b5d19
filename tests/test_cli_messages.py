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
from host.cmd_bench import SUITES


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
