"""``rotorfdi firmware build --tables T --out DIR [--wait-states N]``: the firmware as a C3x
image for a tables image, as files.

The tables are loaded by the firmware's own loader (a bad file: one line on stderr naming it,
exit 1); their number format must be c3x (the generator emits c3x code only; another is
refused, exit 1).  The image: the three programs -- the settling and the settled sample ISR
and the window ends, each generated from its traced tape -- placed in the external SRAM from
0x000100 (the settled ISR's data on chip), and the wrapper -- the vectors, reset, the timer-0
sample ISR that calls them, the background loop that runs the window end -- for a C32-60 at
the tables' rate; every code word checked to disassemble and assemble back to itself.  DIR
gets, per program and for the wrapper, NAME.asm (the source), NAME.lst (the listing) and
NAME.map (its symbols), and firmware.hex (``AAAAAA WWWWWWWW``, every word, address-sorted) and
memory.txt (the memory report, also printed), each file written whole or not at all
(docs/asmgen.md "Building the firmware image", "The interrupt-driven image").
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    """Add the ``firmware`` subcommand (``firmware build``) to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("firmware", help="the firmware as a C3x image", description=__doc__)
    fsub = p.add_subparsers(dest="firmware_command", metavar="ACTION")
    fsub.required = True
    q = fsub.add_parser("build", help="generate, assemble and write the firmware image")
    q.add_argument("--tables", required=True, type=Path, metavar="T",
                   help="network-tables image (c3x)")
    q.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    q.add_argument("--wait-states", type=_wait_states, default=0, metavar="N",
                   help="STRB0 wait states for the memory map (0..7, default %(default)s)")
    p.set_defaults(run=run)


def _wait_states(text: str) -> int:
    """0..7 (the strobe's WTCNT field); anything else is a usage error (exit 2)."""
    try:
        n = int(text)
    except ValueError:
        n = -1
    if not 0 <= n <= 7:
        raise argparse.ArgumentTypeError(f"{text!r}: an integer 0..7 (the WTCNT field)")
    return n


def run(args) -> int:
    """Build and write; TableError, OSError and ValueError propagate to the CLI (exit 1)."""
    from firmware_model.asmgen.build import build
    from firmware_model.loader import load_file
    tables = load_file(args.tables, pipeline=True)
    if tables.number_format != "c3x":
        raise ValueError(f"{args.tables}: number format {tables.number_format}: the firmware "
                         "build generates c3x code only (export the tables for c3x)")
    fw = build(tables, wait_states=args.wait_states, label=str(args.tables))
    written = fw.write(args.out)
    print(fw.memory_report(), end="")
    print(f"\nwrote {len(written)} files to {args.out}:")
    for path in written:
        print(f"  {path}")
    return 0
