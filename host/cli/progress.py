"""Progress bars on stderr, drawn only when stderr is a terminal.

Piped or redirected to a file, stderr carries no bar (no carriage returns in logs).
"""

from __future__ import annotations

import sys

__all__ = ["progress"]


def progress(iterable=None, *, quiet: bool = False, **options):
    """A tqdm bar on stderr (``options`` as tqdm's: total, desc, unit); off when ``quiet`` or
    stderr is not a terminal."""
    from tqdm import tqdm
    stream = sys.stderr
    shown = not quiet and stream is not None and stream.isatty()
    return tqdm(iterable, file=stream, disable=not shown, **options)
