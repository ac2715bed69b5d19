"""The TMS320C32 memory map, written out in full, and a small linker that places firmware arrays.

Word addresses (24-bit) from docs/reference/c3x.md §7.4 [TI SPRU031 §3.2, 'C32 data sheet]:

    000000-7FFFFF  STRB0 external    (boot / program and data SRAM)
    800000-807FFF  reserved
    808000-8097FF  peripherals       DMA0/1, timer 0/1, serial port, strobe control registers
    809800-80FFFF  reserved
    810000-82FFFF  IOSTRB external   (32-bit only; the card's ADC and host-link FIFO)
    830000-87FDFF  reserved
    87FE00-87FEFF  RAM0              256 x 32, single-cycle, dual-access
    87FF00-87FFFF  RAM1              256 x 32, single-cycle, dual-access
    880000-8FFFFF  STRB0 external
    900000-FFFFFF  STRB1 external

Reserved ranges are regions too (kind ``"reserved"``): the map has no gaps, and an access there
raises :class:`UnmappedAddress`, as does an address outside 24 bits.

The linker (:func:`link`) places every firmware array -- per-kernel state, tables, buffers,
the stack -- as one contiguous block in one region, by a policy:

``"onchip"``   in the order given, first fit in RAM0, then RAM1, then external SRAM;
``"hot"``      largest-hot-first: arrays used every sample before those used once per window
               (``hot`` = calls per sample of the owning kernel), largest first within a class;
``"external"`` everything in the external data SRAM (to see the wait-state cost);
plus ``pin={name: region}`` for explicit placement.  The external SRAM is ``sram_words`` words
at the bottom of STRB0 (the populated part of the strobe's window).  An image that does not fit
raises :class:`LinkError` naming the array and the words free in each region.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = ["Region", "ArraySpec", "Placement", "MemoryImage", "UnmappedAddress", "LinkError",
           "c32_map", "C32_MAP", "PERIPHERAL_REGISTERS", "DEVICE_ADDRESSES", "region_of",
           "check_map", "link", "POLICIES", "ONCHIP", "DATA_SRAM"]

POLICIES = ("onchip", "hot", "external")
ONCHIP = ("RAM0", "RAM1")
DATA_SRAM = "STRB0"


class UnmappedAddress(LookupError):
    """An access to a reserved or out-of-range address."""


class LinkError(ValueError):
    """The firmware image does not fit the memory, or a placement request is invalid."""


@dataclass(frozen=True)
class Region:
    """An address range: ``start``..``end`` inclusive, bus ``width`` bits, ``wait_states``.

    ``kind`` is ``"ram"`` (on-chip), ``"external"``, ``"peripheral"`` or ``"reserved"``.
    """

    name: str
    start: int
    end: int
    width: int
    wait_states: int
    kind: str

    @property
    def words(self) -> int:
        """Number of word addresses in the region."""
        return self.end - self.start + 1

    def contains(self, address: int) -> bool:
        """True if ``address`` lies in the region."""
        return self.start <= address <= self.end

    def transfers(self) -> int:
        """Bus transfers per 32-bit word: 32 / physical width (TI SPRU031 §5.3)."""
        return 32 // self.width


PERIPHERAL_REGISTERS = {
    "dma0_ctrl": 0x808000, "dma1_ctrl": 0x808010,
    "timer0_ctrl": 0x808020, "timer0_count": 0x808024, "timer0_period": 0x808028,
    "timer1_ctrl": 0x808030, "timer1_count": 0x808034, "timer1_period": 0x808038,
    "serial0_gctrl": 0x808040,
    "iostrb_ctrl": 0x808060, "strb0_ctrl": 0x808064, "strb1_ctrl": 0x808068,
}
"""Peripheral register addresses used by the firmware [docs/reference/c3x.md §7.4, MAME map
comments]."""

DEVICE_ADDRESSES = {"adc_y1": 0x810000, "adc_y2": 0x810001, "hostlink_fifo": 0x810010}
"""The card's devices on IOSTRB (this model's board layout, not a TI fact)."""


def c32_map(*, strb0_wait: int = 0, strb1_wait: int = 0, iostrb_wait: int = 1,
            strb0_width: int = 32, strb1_width: int = 32) -> tuple[Region, ...]:
    """The 'C32 map with the strobes' wait states and widths (TI SPRU031 §5.3.2-5.3.3).

    Parameters
    ----------
    strb0_wait, strb1_wait, iostrb_wait : int
        Wait-state counts WTCNT (0..7) of each strobe.
    strb0_width, strb1_width : {8, 16, 32}
        Physical memory width of the STRB0/STRB1 banks (IOSTRB is 32-bit only).
    """
    for name, w in (("strb0_wait", strb0_wait), ("strb1_wait", strb1_wait),
                    ("iostrb_wait", iostrb_wait)):
        if isinstance(w, bool) or not isinstance(w, int) or not 0 <= w <= 7:
            raise ValueError(f"{name} must be an integer 0..7 (WTCNT field), got {w!r}")
    for name, w in (("strb0_width", strb0_width), ("strb1_width", strb1_width)):
        if w not in (8, 16, 32):
            raise ValueError(f"{name} must be 8, 16 or 32 bits, got {w!r}")
    return (
        Region("STRB0", 0x000000, 0x7FFFFF, strb0_width, strb0_wait, "external"),
        Region("reserved_800000", 0x800000, 0x807FFF, 32, 0, "reserved"),
        Region("peripherals", 0x808000, 0x8097FF, 32, 0, "peripheral"),
        Region("reserved_809800", 0x809800, 0x80FFFF, 32, 0, "reserved"),
        Region("IOSTRB", 0x810000, 0x82FFFF, 32, iostrb_wait, "external"),
        Region("reserved_830000", 0x830000, 0x87FDFF, 32, 0, "reserved"),
        Region("RAM0", 0x87FE00, 0x87FEFF, 32, 0, "ram"),
        Region("RAM1", 0x87FF00, 0x87FFFF, 32, 0, "ram"),
        Region("STRB0_high", 0x880000, 0x8FFFFF, strb0_width, strb0_wait, "external"),
        Region("STRB1", 0x900000, 0xFFFFFF, strb1_width, strb1_wait, "external"),
    )


C32_MAP = c32_map()


def check_map(regions: Sequence[Region]) -> None:
    """Raise ValueError if regions overlap, leave a gap or leave the 24-bit space."""
    ordered = sorted(regions, key=lambda r: r.start)
    if ordered[0].start != 0 or ordered[-1].end != 0xFFFFFF:
        raise ValueError("the map must cover word addresses 000000-FFFFFF")
    for a, b in zip(ordered, ordered[1:]):
        if b.start != a.end + 1:
            what = "overlaps" if b.start <= a.end else "leaves a gap after"
            raise ValueError(f"region {b.name} {what} {a.name}")


def region_of(address: int, regions: Sequence[Region] = C32_MAP) -> Region:
    """The region holding ``address``; UnmappedAddress if reserved or outside the map."""
    for r in regions:
        if r.contains(address):
            if r.kind == "reserved":
                raise UnmappedAddress(f"address 0x{address:06X} is in {r.name} (no memory)")
            return r
    raise UnmappedAddress(f"address 0x{address:X} is outside the 24-bit 'C32 address space")


@dataclass(frozen=True)
class ArraySpec:
    """A firmware array to place: ``words`` long, ``hot`` = calls per sample of its kernel."""

    name: str
    words: int
    hot: float = 0.0


@dataclass(frozen=True)
class Placement:
    """Where the linker put an array: region name and start address."""

    name: str
    region: str
    start: int
    words: int


@dataclass(frozen=True)
class MemoryImage:
    """The linked image: placements, the map they refer to and the SRAM size."""

    placements: tuple[Placement, ...]
    regions: tuple[Region, ...]
    sram_words: int

    def region(self, name: str) -> Region:
        """The Region an array was placed in."""
        region = next(p.region for p in self.placements if p.name == name)
        return next(r for r in self.regions if r.name == region)

    def words_used(self) -> dict[str, int]:
        """Words used per region (RAM0, RAM1, STRB0), regions with nothing placed included."""
        used = {"RAM0": 0, "RAM1": 0, DATA_SRAM: 0}
        for p in self.placements:
            used[p.region] = used.get(p.region, 0) + p.words
        return used


def link(arrays: Sequence[ArraySpec], *, regions: Sequence[Region] = C32_MAP,
         policy: str = "onchip", pin: Mapping[str, str] | None = None,
         sram_words: int = 32768) -> MemoryImage:
    """Place ``arrays`` (each contiguous, in one region) by ``policy``; see the module notes.

    Parameters
    ----------
    arrays : sequence of ArraySpec
        Distinct names, ``words`` >= 0.
    regions : sequence of Region
        The memory map (e.g. :func:`c32_map` with the configured wait states).
    policy : {'onchip', 'hot', 'external'}
        Placement order and target regions.
    pin : mapping, optional
        Array name -> region name ('RAM0', 'RAM1' or 'STRB0'), placed before the rest.
    sram_words : int
        Populated external data SRAM at the bottom of STRB0.

    Raises
    ------
    LinkError
        Unknown policy, array or region; duplicate names; an array that fits nowhere.
    """
    if policy not in POLICIES:
        raise LinkError(f"placement policy {policy!r}; expected one of {POLICIES}")
    pin = dict(pin or {})
    names = [a.name for a in arrays]
    if len(set(names)) != len(names):
        raise LinkError("duplicate array names in the image")
    unknown = sorted(set(pin) - set(names))
    if unknown:
        raise LinkError(f"pin names unknown arrays: {', '.join(unknown)}")
    capacity = _capacities(regions, sram_words)
    bad = sorted(set(pin.values()) - set(capacity))
    if bad:
        raise LinkError(f"pin names unknown regions: {', '.join(bad)} (use {', '.join(capacity)})")
    free = {name: [start, words] for name, (start, words) in capacity.items()}
    order = _order([a for a in arrays if a.name not in pin], policy)
    placed = [_place(a, [pin[a.name]], free) for a in arrays if a.name in pin]
    targets = [DATA_SRAM] if policy == "external" else [*ONCHIP, DATA_SRAM]
    placed += [_place(a, targets, free) for a in order]
    by_name = {p.name: p for p in placed}
    return MemoryImage(tuple(by_name[n] for n in names), tuple(regions), sram_words)


def _capacities(regions: Sequence[Region], sram_words: int) -> dict[str, tuple[int, int]]:
    by_name = {r.name: r for r in regions}
    if not 0 <= sram_words <= by_name[DATA_SRAM].words:
        raise LinkError(f"sram_words {sram_words} does not fit the STRB0 window")
    return {"RAM0": (by_name["RAM0"].start, by_name["RAM0"].words),
            "RAM1": (by_name["RAM1"].start, by_name["RAM1"].words),
            DATA_SRAM: (by_name[DATA_SRAM].start, sram_words)}


def _order(arrays: list[ArraySpec], policy: str) -> list[ArraySpec]:
    if policy != "hot":
        return arrays
    return sorted(arrays, key=lambda a: (-a.hot, -a.words))


def _place(a: ArraySpec, targets: list[str], free: dict) -> Placement:
    if isinstance(a.words, bool) or not isinstance(a.words, int) or a.words < 0:
        raise LinkError(f"array {a.name}: size {a.words!r} words")
    for region in targets:
        start, left = free[region]
        if a.words <= left:
            free[region] = [start + a.words, left - a.words]
            return Placement(a.name, region, start, a.words)
    report = ", ".join(f"{r} {free[r][1]} free" for r in free)
    raise LinkError(f"firmware image does not fit: array {a.name!r} needs {a.words} words "
                    f"in {'/'.join(targets)} ({report})")
