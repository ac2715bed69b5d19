"""`rotorfdi evaluate --tables TABLES DIR_OR_FILES [--json]`: host float64 recall.

Diagnoses every decision window of labelled recordings with the tables' network (float64 on the
host, or ``--format`` to recall in a target format) and prints the confusion matrix in the
paper's layout (rows = inferred result, columns = true condition).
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
    pct = percent_table(ev.confusion)
    if args.json:
        json.dump({"accuracy": ev.accuracy, "labels": list(ev.labels),
                   "confusion": ev.confusion.tolist(), "percent": pct.round(2).tolist(),
                   "windows": int(len(ev.true)), "format": args.fmt}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(confusion_text(ev.labels, pct, title=f"{len(ev.true)} windows from {len(recs)} "
                         f"recordings, {args.fmt} recall"))
    return 0
