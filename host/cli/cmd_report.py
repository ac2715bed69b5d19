"""``rotorfdi report LOG.jsonl [--plot DIR] [--json]``: a saved diagnosis log read back.

The log is what ``rotorfdi run --out`` wrote (one JSON line per window; an interrupted run's
``LOG.jsonl.part`` reads the same).  Prints each recording's verdict line as ``run`` does
(host.report.verdict_text) and with ``--plot DIR`` writes the same timelines (host.timeline).
``--json`` prints one object: ``classes``, ``verdicts`` {recording: Verdict.as_dict} and
``plots``.  A line that is not such a record is refused with one line naming the file, the
line and the field (exit 1).
"""

from __future__ import annotations

import json
from pathlib import Path

from host.errors import RecordingError

__all__ = ["add_parser", "run", "read_log"]

_NUMBER = (int, float)


def add_parser(sub) -> None:
    """Add the ``report`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("report", help="verdicts and timelines of a run's diagnosis log",
                       description=__doc__)
    p.add_argument("log", type=Path, metavar="LOG.jsonl")
    p.add_argument("--plot", type=Path, metavar="DIR",
                   help="write one timeline PNG per recording here")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Read the log, print the verdicts, write the plots."""
    from host.report import verdict_text, verdicts

    classes, windows = read_log(args.log)
    found = verdicts(windows, classes)
    plots = []
    if args.plot:
        from host.timeline import timelines
        plots = [str(p) for p in timelines(args.plot, windows, classes)]
    if args.json:
        print(json.dumps({"classes": classes, "plots": plots,
                          "verdicts": {k: v.as_dict() for k, v in found.items()}}))
        return 0
    for v in found.values():
        print(verdict_text(v))
    if plots:
        print(f"timelines: {', '.join(plots)}")
    return 0


def read_log(path: Path) -> tuple[list[str], list[dict]]:
    """(classes, window records) of a ``run --out`` log; RecordingError on a bad line."""
    from firmware_model.undecided import UNDECIDED_LABEL

    classes, windows = None, []
    with open(path, encoding="utf-8") as fh:
        for n, text in enumerate(fh, 1):
            if not text.strip():
                continue
            try:
                w = json.loads(text)
            except json.JSONDecodeError as exc:
                raise RecordingError(path, f"not JSON ({exc.msg})", line=n) from None
            if not isinstance(w, dict):
                raise RecordingError(path, "not a window record (a JSON object)", line=n)
            _check(w, path, n)
            if classes is None:
                classes = w["classes"]
            elif w["classes"] != classes:
                raise RecordingError(path, "other classes than the first line's", line=n,
                                     field="classes")
            if w["class"] not in classes and w["class"] != UNDECIDED_LABEL:
                raise RecordingError(path, f"{w['class']!r} is not one of the classes", line=n,
                                     field="class")
            if len(w["scores"]) != len(classes):
                raise RecordingError(path, f"{len(w['scores'])} scores for {len(classes)} "
                                     "classes", line=n, field="scores")
            windows.append(w)
    if not windows:
        raise RecordingError(path, "no window records (not a rotorfdi run --out log?)")
    return classes, windows


def _check(w: dict, path, n: int) -> None:
    """Each field the verdicts and timelines read, with its type."""
    want = {"recording": str, "window": int, "t": _NUMBER, "class": str, "alarm": bool,
            "scores": list, "classes": list, "rpm": (*_NUMBER, type(None))}
    for field, kind in want.items():
        if field not in w:
            raise RecordingError(path, "missing (a log written by rotorfdi run --out has it)",
                                 line=n, field=field)
        if not isinstance(w[field], kind) or (kind is int and isinstance(w[field], bool)):
            raise RecordingError(path, f"{str(w[field])[:20]!r} has the wrong type", line=n,
                                 field=field)
    if not all(isinstance(c, str) for c in w["classes"]) \
            or not all(isinstance(v, _NUMBER) and not isinstance(v, bool) for v in w["scores"]):
        raise RecordingError(path, "classes must be names, scores numbers", line=n)
