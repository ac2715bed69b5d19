"""`rotorfdi evaluate --tables TABLES DIR_OR_FILES [--json]`: host float64 recall.

Diagnoses every decision window of labelled recordings with the tables' network (float64 on the
host, or ``--format`` to recall in a target format) and prints the confusion matrix in the
paper's layout (rows = inferred result, columns = true condition).  Windows the firmware's rule
leaves undecided (no valid shaft angle for features that need it, a clipped or flat probe;
firmware_model.undecided) are an extra 'undecided' row and count as not correct; ``--json``
gives their count (``undecided``, ``undecided_per_condition``) beside the confusion matrix of
the decided windows.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from firmware_model.loader import load_file
from host.evaluate import evaluate
from host.inputs import read_recordings
from host.report import confusion_text, percent_table

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="diagnose labelled recordings on the host",
                       description=__doc__)
    p.add_argument("inputs", nargs="+", metavar="DIR_OR_FILES")
    p.add_argument("--tables", required=True, type=Path, metavar="TABLES")
    p.add_argument("--format", dest="fmt", default="float64", help="recall format (float64)")
    p.add_argument("--restart", type=int, default=None, help="only recordings of this restart")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    tables = load_file(args.tables)
    recs = read_recordings(args.inputs, restart=args.restart, quiet=args.json)
    ev = evaluate(tables, recs, fmt=args.fmt)
    n_und = int(ev.undecided.sum())
    pct = percent_table(ev.confusion, ev.undecided)
    if args.json:
        json.dump({"accuracy": ev.accuracy, "labels": list(ev.labels),
                   "confusion": ev.confusion.tolist(), "percent": pct[:-1].round(2).tolist(),
                   "undecided": n_und,
                   "undecided_per_condition": dict(zip(ev.labels, ev.undecided.tolist())),
                   "undecided_percent": pct[-1].round(2).tolist(),
                   "windows": int(len(ev.true)), "format": args.fmt}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(confusion_text(ev.labels, pct if n_und else pct[:-1],
                         title=f"{len(ev.true)} windows from {len(recs)} recordings, "
                               f"{args.fmt} recall, {n_und} undecided (not correct)"))
    return 0
