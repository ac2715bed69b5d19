"""Every `rotorfdi ... --help` text, as the parser prints it at a fixed width of 100 columns.

`python tests/help_texts.py --write` stores them under tests/data/help/; tests/test_help_texts.py
holds the parser to them byte for byte, so a restructure that moves the subcommand modules cannot
change what a user reads.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
from pathlib import Path

HELP_DIR = Path(__file__).resolve().parent / "data" / "help"
WIDTH = "100"


def _commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    yield path
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _commands(child, path + (name,))


def help_texts() -> dict[str, str]:
    """{file name: help text} for the top level and every (sub)subcommand."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = WIDTH
    try:
        from host.cli import build_parser
        texts = {}
        for path in _commands(build_parser()):
            out = io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
                build_parser().parse_args([*path, "--help"])
            texts["-".join(("rotorfdi",) + path) + ".txt"] = out.getvalue()
        return texts
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/help_texts.py --write")
    HELP_DIR.mkdir(parents=True, exist_ok=True)
    for name, text in help_texts().items():
        (HELP_DIR / name).write_text(text, encoding="utf-8")
    print(f"{len(help_texts())} help texts in {HELP_DIR}")
