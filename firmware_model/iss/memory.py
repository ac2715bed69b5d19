"""Simulated memory: 256-word pages in one int64 array, found through a 64 K-entry page map.

Which pages exist follows ``firmware_model.memmap``: RAM0, RAM1 and the peripheral block
always, ``sram_words`` of external SRAM at the bottom of STRB0, and any page a loaded program
touches; a reserved address raises :class:`~firmware_model.memmap.UnmappedAddress`.  Words are
held as 0 .. 2**32 - 1.  A device page (devices.py: the timers' and the IOSTRB devices') is
backed too, and marked in the map as ``-2 - page``, so the loop sends its accesses to the
device model; from Python, ``read`` and ``write`` see its backing words.
"""

from __future__ import annotations

import numpy as np

from ..memmap import C32_MAP, DATA_SRAM, region_of
from . import layout as L
from .devices import DEVICE_PAGES

__all__ = ["Memory"]


class Memory:
    """The backing array ``data`` and the page map ``pages`` the loop reads."""

    def __init__(self, regions=C32_MAP, sram_words: int = 0x10000):
        self.regions = tuple(regions)
        self.pages = np.full(L.NPAGES, -1, dtype=np.int64)
        self.data = np.zeros(0, dtype=np.int64)
        wanted = []
        for r in self.regions:
            if r.kind in ("ram", "peripheral"):
                wanted += range(r.start >> L.PAGE_BITS, (r.end >> L.PAGE_BITS) + 1)
            elif r.name == DATA_SRAM and sram_words:
                wanted += range(r.start >> L.PAGE_BITS,
                                (r.start + sram_words - 1 >> L.PAGE_BITS) + 1)
        self._back(wanted + list(DEVICE_PAGES))
        self.pages[list(DEVICE_PAGES)] = -2 - self.pages[list(DEVICE_PAGES)]

    def _back(self, pages) -> None:
        new = [p for p in dict.fromkeys(pages) if self.pages[p] == -1]
        if not new:
            return
        first = len(self.data) // L.PAGE
        self.pages[new] = np.arange(first, first + len(new))
        self.data = np.concatenate([self.data, np.zeros(len(new) * L.PAGE, dtype=np.int64)])

    def back(self, addresses) -> None:
        """Back the pages holding ``addresses`` (each must be mapped, not reserved)."""
        for a in addresses:
            region_of(a, self.regions)               # UnmappedAddress if reserved
        self._back([a >> L.PAGE_BITS for a in addresses])

    def _index(self, address: int) -> int:
        region = region_of(address, self.regions)    # UnmappedAddress if reserved
        p = self.pages[address >> L.PAGE_BITS]
        if p < -1:
            p = -2 - p
        elif p < 0:
            raise KeyError(f"0x{address:06X} ({region.name}) is not backed by the simulator")
        return int(p) * L.PAGE + (address & (L.PAGE - 1))

    def read(self, address: int) -> int:
        """The 32-bit word at ``address``."""
        return int(self.data[self._index(address)])

    def write(self, address: int, word: int) -> None:
        """Store a 32-bit word (a negative value is taken as two's complement)."""
        self.data[self._index(address)] = word & 0xFFFFFFFF
