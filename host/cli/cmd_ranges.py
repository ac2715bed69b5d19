"""``rotorfdi ranges``: each firmware variable's range in float64 and a Q format for it.

    rotorfdi ranges RECORDINGS... --tables TABLES [--word 32] [--guard 2] [--json]

Runs the float64 firmware (the tables' front end and network) over the recordings (files or
folders), records every stored variable by name (host.ranges) and prints one line per variable:
max |x|, the 99.99th percentile of |x|, the smallest nonzero |x|, the dynamic range in bits,
the proposed Qm.n (m counts the sign) at ``--word`` bits with ``--guard`` guard bits, the
headroom above max |x| in bits, the bits the smallest value keeps, and where one Q format of
the word cannot hold the variable (one sign over more dynamic range than word - guard bits)
"normalised" and why: ``train --format fixedNN`` gives it a mantissa with its own exponent;
a variable taking both signs is marked "crosses
zero" (its smallest values are zero crossings that round to 0, not a scale).
docs/arithmetic-fixed.md, "Range analysis and proposed formats".
"""

from __future__ import annotations

import json
from pathlib import Path

from host.ranges import DEFAULT_GUARD

__all__ = ["add_parser", "run", "table_text", "note"]


def add_parser(sub) -> None:
    """Add the ``ranges`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("ranges", help="per-variable ranges and proposed Q formats",
                       description=__doc__)
    p.add_argument("recordings", nargs="+", metavar="RECORDINGS")
    p.add_argument("--tables", type=Path, required=True, metavar="TABLES")
    p.add_argument("--word", type=int, default=32, metavar="BITS", help="16, 24 or 32")
    p.add_argument("--guard", type=int, default=DEFAULT_GUARD, metavar="BITS",
                   help=f"guard bits ({DEFAULT_GUARD})")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Collect, propose, print; bad word/guard, tables or recordings: one line, exit 1."""
    from firmware_model.loader import load_file
    from host.cli.inputs import read_recordings
    from host.ranges import check_word, collect_ranges, propose
    check_word(args.word, args.guard)          # before the long run
    tables = load_file(args.tables, pipeline=True)
    recs = read_recordings(args.recordings, quiet=args.json)
    ranges, unnamed = collect_ranges(recs, tables)
    proposals = [propose(r, word=args.word, guard=args.guard) for r in ranges.values()]
    if args.json:
        print(json.dumps({"word": args.word, "guard": args.guard, "recordings": len(recs),
                          "unnamed_scratch_calls": unnamed,
                          "variables": [_as_dict(p) for p in proposals]}))
    else:
        print(table_text(proposals))
        misfits = [p.range.name for p in proposals if not p.fits]
        print(f"{len(proposals)} variables, {len(recs)} recordings; {len(misfits)} cannot "
              f"live in one {args.word}-bit fixed format with {args.guard} guard bits"
              + (f": {', '.join(misfits)}" if misfits else ""))
        if unnamed:
            print(f"{unnamed} kernel calls took a rare path (an RLS reset): their scratch "
                  "words are not in the table")
    return 0


def note(p) -> str:
    """Why one Q format cannot hold the variable (host.ranges.needs: it gets a normalised
    word), or that a signed one's smallest values are zero crossings."""
    from host.ranges import needs
    why = needs(p)
    if why:
        return f"normalised: {why}"
    return "" if p.fits else "crosses zero: |x| below the lsb rounds to 0"


def _g(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def _b(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def table_text(proposals) -> str:
    """The table: one line per variable."""
    head = ("variable", "max |x|", "p99.99", "min nonzero", "range bits", "format",
            "headroom", "min keeps", "")
    rows = [(p.range.name, _g(p.range.max_abs), _g(p.range.p_high), _g(p.range.min_nonzero),
             _b(p.range.dynamic_bits), p.qformat, _b(p.headroom), _b(p.resolution_bits),
             note(p)) for p in proposals]
    width = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head) - 1)]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                       enumerate(zip(r, width))) + ("  " + r[-1] if r[-1] else "")
             for r in [head, *rows]]
    return "\n".join(lines)


def _as_dict(p) -> dict:
    r = p.range
    return {"name": r.name, "count": r.count, "max_abs": r.max_abs, "p99_99": r.p_high,
            "min_nonzero": r.min_nonzero, "signed": r.signed,
            "dynamic_bits": None if r.dynamic_bits is None else round(r.dynamic_bits, 3),
            "format": p.qformat, "int_bits": p.int_bits, "frac": p.frac,
            "headroom_bits": None if p.headroom is None else round(p.headroom, 3),
            "min_keeps_bits": None if p.resolution_bits is None else
            round(p.resolution_bits, 3),
            "fits": p.fits, "needs": note(p) or None}
