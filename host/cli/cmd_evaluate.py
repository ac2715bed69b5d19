"""`rotorfdi evaluate --tables TABLES DIR_OR_FILES [--json]`: host float64 recall.

Diagnoses every decision window of labelled recordings with the tables' network (float64 on the
host, or ``--format`` to recall in a target format) and prints the confusion matrix in the
paper's layout (rows = inferred result, columns = true condition).  Windows the firmware's rule
leaves undecided (no valid shaft angle for features that need it, a clipped or flat probe;
firmware_model.undecided) are an extra 'undecided' row and count as not correct.

It says what it scores: one line per recording (condition, restart, windows, correct,
undecided).  ``--restart N`` keeps only restart N, ``--exclude-restart N`` (repeatable) leaves
restart N out.  The tables carry no record of what they were trained on, so a recording of
restart 0 -- the training run of a `rotorfdi simulate --all-conditions` folder -- is scored with
a warning on stderr (and in the JSON ``warnings``).

``--json``: one object; ``confusion`` (window counts of the decided windows) and ``percent``
(of each true condition's windows) both have rows = true condition, columns = result, as its
``rows`` and ``columns`` keys say (host.report.confusion_json); ``undecided``,
``undecided_per_condition``, ``undecided_percent``, ``recordings`` and ``excluded``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from firmware_model.loader import load_file
from firmware_model.undecided import UNDECIDED_LABEL
from host.cli.inputs import read_recordings
from host.conditions import not_one_of
from host.errors import RecordingError
from host.evaluate import evaluate
from host.report import confusion_json, confusion_text, percent_table
from host.train import recording_name

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="diagnose labelled recordings on the host",
                       description=__doc__)
    p.add_argument("inputs", nargs="+", metavar="DIR_OR_FILES")
    p.add_argument("--tables", required=True, type=Path, metavar="TABLES")
    p.add_argument("--format", dest="fmt", default="float64", help="recall format (float64)")
    p.add_argument("--restart", type=int, default=None, help="only recordings of this restart")
    p.add_argument("--exclude-restart", type=int, action="append", default=[], metavar="N",
                   help="leave out the recordings of restart N (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Score the recordings; 1 on a bad file, tables or label."""
    tables = load_file(args.tables)
    read = read_recordings(args.inputs, restart=args.restart, quiet=args.json)
    excluded = {str(k) for k in args.exclude_restart}
    recs = [r for r in read if str(r.metadata.get("restart")) not in excluded]
    left_out = [recording_name(r, 0) for r in read if str(r.metadata.get("restart")) in excluded]
    if not recs:
        raise RecordingError(args.inputs[0], "every recording is of an excluded restart "
                                             f"({', '.join(sorted(excluded))})")
    _check(recs, tables)
    ev = evaluate(tables, recs, fmt=args.fmt)
    scored = _per_recording(ev, recs)
    warnings = _warnings(recs)
    for w in warnings:
        print(f"rotorfdi evaluate: warning: {w}", file=sys.stderr)
    n_und = int(ev.undecided.sum())
    if args.json:
        json.dump({"accuracy": ev.accuracy, **confusion_json(ev.labels, ev.confusion,
                                                             ev.undecided),
                   "undecided": n_und,
                   "undecided_per_condition": dict(zip(ev.labels, ev.undecided.tolist())),
                   "windows": int(len(ev.true)), "format": args.fmt, "recordings": scored,
                   "excluded": left_out,
                   "warnings": warnings}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(f"scoring {len(recs)} recordings"
          + (f" ({len(left_out)} of restart {', '.join(sorted(excluded))} left out)"
             if left_out else "") + ":")
    for r in scored:
        print(f"  {r['recording']} ({r['condition']}, restart {r['restart'] or '-'}): "
              f"{r['correct']} of {r['windows']} windows correct, {r['undecided']} undecided")
    pct = percent_table(ev.confusion, ev.undecided)
    print(confusion_text(ev.labels, pct if n_und else pct[:-1],
                         title=f"{len(ev.true)} windows from {len(recs)} recordings, "
                               f"{args.fmt} recall, {n_und} undecided (not correct)"))
    return 0


def _check(recs, tables) -> None:
    """Each recording at the tables' rate and labelled with one of their classes."""
    fs, labels = tables.config.fs, tables.network.labels
    for i, rec in enumerate(recs):
        name = recording_name(rec, i)
        if abs(rec.fs - fs) > 1e-9 * fs:
            raise RecordingError(name, f"sample rate {rec.fs:g} Hz, the tables are for {fs:g} Hz: "
                                       f"convert it with rotorfdi resample REC --fs {fs:g} "
                                       "--out NEW.csv", field="sample_rate_hz")
        if "condition" not in rec.metadata:
            raise RecordingError(name, "no condition label: evaluate scores labelled "
                                       "recordings (rotorfdi run diagnoses unlabelled ones)",
                                 field="condition")
        if rec.metadata["condition"] not in labels:
            raise RecordingError(name, "condition " + not_one_of(
                rec.metadata["condition"], labels, "one of the tables' classes"),
                field="condition")


def _per_recording(ev, recs) -> list[dict]:
    """Name, condition, restart, windows, correct and undecided windows of each recording."""
    out = []
    for i, rec in enumerate(recs):
        mine = ev.recording == i
        pred = ev.predicted[mine]
        out.append({"recording": recording_name(rec, i),
                    "condition": str(rec.metadata["condition"]),
                    "restart": rec.metadata.get("restart"), "windows": int(mine.sum()),
                    "correct": int(np.sum(pred == ev.true[mine])),
                    "undecided": int(np.sum(pred == UNDECIDED_LABEL))})
    return out


def _warnings(recs) -> list[str]:
    """A warning when restart-0 recordings (the simulator's training runs) are scored."""
    zero = [recording_name(r, i) for i, r in enumerate(recs)
            if str(r.metadata.get("restart")) == "0"]
    if not zero:
        return []
    return [f"{len(zero)} of the {len(recs)} recordings are restart 0, the training runs of "
            "rotorfdi simulate --all-conditions: if the tables were trained on them the score "
            "is not a test (the tables do not record their training data; --exclude-restart 0 "
            f"leaves them out): {', '.join(zero)}"]
