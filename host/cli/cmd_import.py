"""`rotorfdi import mafaulda|cwru|csv FILE --out REC.csv [--condition NAME] ...`.

Converts a recording from a public layout (docs/recording-format.md "Importers") or a generic \
CSV into the
rotorfdi recording format (docs/recording-format.md): anti-alias filtered and resampled to the
acquisition rate, keyphasor pulses found on the tachometer waveform, condition label added.

  mafaulda  MaFaulDa CSV, 50 kHz, tachometer in column 1 (accelerometers integrated twice);
            the class from its folders (imbalance/, vertical-misalignment/, overhang/cage_fault/)
  cwru      CWRU .mat, drive-end accelerometer, keyphasor synthesised from the RPM (--rpm);
            the class from the file's number (12 kHz drive-end set: 97 normal, 105 inner-race..)
  csv       generic probe CSV: --fs-in HZ --map y1=COL,y2=COL[,tach=COL] [--scale-to-um X]
            (columns counted from 1, as the metadata and error messages name them)

The label is checked (host.conditions): a known condition as written (the simulator's and the
data sets' own: inner-race, ball, outer-race, cage, horizontal-misalignment, ...), or a class of
your own given with --new-condition NAME; a near-miss such as 'imbalanse' or 'Normal' is a usage
error naming the known condition meant.  --condition overrides the class the file says.

--span A:B keeps that part of the imported recording (fractions of its length, cut after the
filtering, so two spans are two pieces of one signal): --span 0:0.5 and --span 0.5:1 give a
training and a test half that share no sample.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from host.conditions import check_condition
from host.errors import RecordingError
from host.recording import span, write_recording

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="convert public or generic data to a recording",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("layout", choices=("mafaulda", "cwru", "csv"))
    p.add_argument("file", type=Path)
    p.add_argument("--out", required=True, type=Path, metavar="REC.csv")
    label = p.add_mutually_exclusive_group()
    label.add_argument("--condition", help="known condition written into the metadata")
    label.add_argument("--new-condition", metavar="NAME",
                       help="a condition of your own (not a known one) written instead")
    p.add_argument("--rate", type=float, default=200.0, help="output sample rate, Hz (200)")
    p.add_argument("--span", metavar="A:B",
                   help="keep this part, fractions of the length: 0:0.5 the first half")
    p.add_argument("--fs-in", type=float, help="source sample rate, Hz (csv; mafaulda 50000)")
    p.add_argument("--rpm", type=float, help="shaft speed for cwru when the file has none")
    p.add_argument("--map", help="csv columns, counted from 1: y1=1,y2=2[,tach=3]")
    p.add_argument("--scale-to-um", type=float, default=1.0, help="csv unit -> micrometres")
    p.add_argument("--delimiter", default=",", help="csv delimiter (,)")
    p.add_argument("--skip-rows", type=int, default=0, help="csv header rows to skip")
    p.set_defaults(run=run)


def run(args) -> int:
    """Import and write; 2 on a bad --condition, 1 on a bad file."""
    label = args.new_condition or args.condition
    try:
        if label is not None:
            check_condition(label, new=[args.new_condition] if args.new_condition else [])
        part = None if args.span is None else _span(args.span)
    except ValueError as exc:
        print(f"rotorfdi import: error: {exc}", file=sys.stderr)
        return 2
    from host.importers import import_cwru, import_generic_csv, import_mafaulda  # scipy
    if args.layout == "mafaulda":
        extra = {"fs_in": args.fs_in} if args.fs_in else {}
        rec = import_mafaulda(args.file, fs=args.rate, **extra)
    elif args.layout == "cwru":
        rec = import_cwru(args.file, fs=args.rate, rpm=args.rpm)
    else:
        missing = [opt for opt, value in (("--fs-in", args.fs_in), ("--map", args.map))
                   if value is None]
        if missing:
            raise RecordingError(args.file, f"the csv layout needs {' and '.join(missing)}")
        rec = import_generic_csv(args.file, fs_in=args.fs_in,
                                 mapping=_mapping(args.file, args.map), fs=args.rate,
                                 scale_to_um=args.scale_to_um, delimiter=args.delimiter,
                                 skip_rows=args.skip_rows)
    if label is not None:
        rec.metadata["condition"] = label
    if part is not None:
        rec = span(rec, round(part[0] * rec.n), round(part[1] * rec.n))
        rec.metadata["span"] = args.span
    write_recording(rec, args.out)
    cond = rec.metadata.get("condition")
    print(f"{args.out}: {rec.n} samples at {rec.fs:g} Hz, {len(rec.keyphasor)} keyphasor pulses, "
          + (f"condition {cond}" if cond else "no condition (give --condition to label it)"))
    return 0


def _span(text: str) -> tuple[float, float]:
    """--span A:B -> (A, B), fractions with 0 <= A < B <= 1."""
    a, sep, b = text.partition(":")
    try:
        lo, hi = float(a), float(b)
    except ValueError:
        lo = hi = float("nan")
    if not sep or not 0 <= lo < hi <= 1:
        raise ValueError(f"--span '{text}': expected A:B, fractions of the recording with "
                         "0 <= A < B <= 1 (0:0.5 the first half)")
    return lo, hi


def _mapping(path: Path, text: str) -> dict:
    """--map text -> {name: column}, columns counted from 1."""
    out = {}
    for item in text.split(","):
        key, _, col = item.partition("=")
        if key.strip() not in ("y1", "y2", "tach") or not col.strip().isdigit() \
                or int(col) < 1:
            raise RecordingError(path, f"bad --map item '{item}': expected y1=COL, y2=COL, "
                                       "tach=COL with columns counted from 1", field="--map")
        out[key.strip()] = int(col)
    return out

