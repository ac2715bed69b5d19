"""`rotorfdi resample REC --fs HZ --out REC2`: a recording at another sample rate.

The probes go through the importers' polyphase resampler (host.importers.decimate: zero-phase
Kaiser FIR, pass band 0.4 f, >= 60 dB from 0.5 f, f the lower of the two rates); the keyphasor
pulse times are kept as they are, not resampled as a waveform (a pulse after the last new
sample is dropped); the metadata gains ``resampled_from_hz``.  Use it when `run`, `evaluate` or
`train` refuse a recording at another rate than the tables' or the other recordings'.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    """Add the ``resample`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("resample", help="resample a recording to another rate",
                       description=__doc__)
    p.add_argument("recording", type=Path, metavar="REC")
    p.add_argument("--fs", required=True, type=float, metavar="HZ", help="new sample rate")
    p.add_argument("--out", required=True, type=Path, metavar="REC2")
    p.set_defaults(run=run)


def run(args) -> int:
    """Read, resample, write; 2 on a non-positive --fs, 1 on a bad recording."""
    if not args.fs > 0:
        print("rotorfdi resample: error: --fs must be positive", file=sys.stderr)
        return 2
    from host.importers import resample_recording
    from host.recording import read_recording, write_recording
    rec = read_recording(args.recording)
    out = resample_recording(rec, args.fs)
    write_recording(out, args.out)
    print(f"{args.out}: {out.n} samples at {out.fs:g} Hz from {rec.n} at {rec.fs:g} Hz, "
          f"{len(out.keyphasor)} of {len(rec.keyphasor)} keyphasor pulses kept")
    return 0
