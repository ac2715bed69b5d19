"""`rotorfdi import mafaulda|cwru|csv FILE --out REC.csv [--condition NAME] ...`.

Converts a recording from a public layout (docs/recording-format.md "Importers") or a generic CSV into the
rotorfdi recording format (docs/recording-format.md): anti-alias filtered and resampled to the
acquisition rate, keyphasor pulses found on the tachometer waveform, condition label added.

  mafaulda  MaFaulDa CSV, 50 kHz, tachometer in column 1 (accelerometers integrated twice)
  cwru      CWRU .mat, drive-end accelerometer, keyphasor synthesised from the RPM (--rpm)
  csv       generic probe CSV: --fs-in HZ --map y1=COL,y2=COL[,tach=COL] [--scale-to-um X]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from host.errors import RecordingError
from host.importers import import_cwru, import_generic_csv, import_mafaulda
from host.recording import write_recording

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="convert public or generic data to a recording",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("layout", choices=("mafaulda", "cwru", "csv"))
    p.add_argument("file", type=Path)
    p.add_argument("--out", required=True, type=Path, metavar="REC.csv")
    p.add_argument("--condition", help="condition label written into the metadata")
    p.add_argument("--rate", type=float, default=200.0, help="output sample rate, Hz (200)")
    p.add_argument("--fs-in", type=float, help="source sample rate, Hz (csv; mafaulda 50000)")
    p.add_argument("--rpm", type=float, help="shaft speed for cwru when the file has none")
    p.add_argument("--map", help="csv columns, 0-based: y1=0,y2=1[,tach=2]")
    p.add_argument("--scale-to-um", type=float, default=1.0, help="csv unit -> micrometres")
    p.add_argument("--delimiter", default=",", help="csv delimiter (,)")
    p.add_argument("--skip-rows", type=int, default=0, help="csv header rows to skip")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.layout == "mafaulda":
        extra = {"fs_in": args.fs_in} if args.fs_in else {}
        rec = import_mafaulda(args.file, fs=args.rate, **extra)
    elif args.layout == "cwru":
        rec = import_cwru(args.file, fs=args.rate, rpm=args.rpm)
    else:
        if args.fs_in is None or args.map is None:
            raise RecordingError(args.file, "the csv layout needs --fs-in and --map")
        rec = import_generic_csv(args.file, fs_in=args.fs_in,
                                 mapping=_mapping(args.file, args.map), fs=args.rate, scale_to_um=args.scale_to_um,
                                 delimiter=args.delimiter, skip_rows=args.skip_rows)
    if args.condition:
        rec.metadata["condition"] = args.condition
    write_recording(rec, args.out)
    print(f"{args.out}: {rec.n} samples at {rec.fs:g} Hz, {len(rec.keyphasor)} keyphasor pulses")
    return 0


def _mapping(path: Path, text: str) -> dict:
    out = {}
    for item in text.split(","):
        key, _, col = item.partition("=")
        if key.strip() not in ("y1", "y2", "tach") or not col.strip().isdigit():
            raise RecordingError(path, f"bad --map item {item!r}: expected y1=COL, y2=COL, "
                                       "tach=COL", field="--map")
        out[key.strip()] = int(col)
    return out

