"""Cycle accounting: a kernel call's executed mnemonics -> cycles, with call and memory costs.

Per kernel call (docs/design.md "Cycle counting"):

    cycles = cycles_of(counts)                       the call's own instruction mix (cycles.py)
           + bus charges of its memory accesses      WAIT / XWRITE / XBUS, cycles.py

Every kernel is inline in the ISR (each has one call site: docs/firmware.md "Modelled
cycles"), so no call costs a CALL or a RETS.

Memory accesses are attributed by an approximation (docs/firmware.md): every LDF/LDI (read)
and STF/STI (write) of a kernel goes to the region its *home array* (its state block) was
placed in, every PUSH/PUSHF (write) and POP/POPF (read) to the region of the stack -- but
for a kernel with a *scratch* array apart from its home (the recall: its home the read-only
``sonfin_tables``, its stored words in ``sonfin_scratch``) the writes go to the scratch's
region: a read-only home is never written.  Its reads: the mix does not tell a table read
from a scratch read (both LDF), but the recall reads each table word once a call
(dsp.sonfin.SonfinWords.table_reads), so that many are charged at the home and the rest --
its own stored words read back, its literal constants -- at the scratch's region (the
literals counted there too: on chip both by default; until 2026-12-18 every read was the
tables', which at w wait states on STRB0 charged the recall w cycles for each of its ~1 000
on-chip reads).  An access
to an external region with w wait states and a b-bit bus costs t = 32/b transfers of 1 + w
cycles (read) or 2 + w (write) instead of 1 (docs/reference/c3x.md §7.4): the extra cycles are
charged as ``WAIT`` = t w per access, ``XWRITE`` = t per write, ``XBUS`` = t - 1 per access.
On-chip RAM and the peripheral bus cost nothing extra.  Counts are per stream: a batch of streams
runs the same instructions (data-independent control flow), so one ledger serves the batch.

The float64 reference format counts its elementary functions as one pseudo-op each (RECIP,
RSQRT, SQRT, EXP, SIN, COS, LOG, ASINH: numpy does the work); they are priced as the instruction
mix of the firmware's own routine (dsp.formats.elementary run once in c3x).  Priced alone, those
mixes take no part in a kernel's modelled schedule (:meth:`Ledger.model`), where c3x's own
routine instructions fold and pair: float64's modelled cycles are therefore an upper estimate of the
c3x schedule's (measured: CT period mean 1 596 against 1 310, docs/performance.md).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

from dsp.formats import make_arith
from firmware_model.cycles import cycles_of
from firmware_model.memmap import Region

__all__ = ["ROUTINES", "KernelStats", "bus_charges", "routine_mix",
           "expand", "Ledger"]

_READS, _WRITES = ("LDF", "LDI"), ("STF", "STI")
_STACK_READS, _STACK_WRITES = ("POP", "POPF"), ("PUSH", "PUSHF")
ROUTINES = {"RECIP": ("recip", 1.5), "RSQRT": ("rsqrt", 1.5), "SQRT": ("sqrt", 1.5),
            "EXP": ("exp", -0.5), "SIN": ("sin", 0.3), "COS": ("cos", 0.3),
            "LOG": ("log", 1.5), "ASINH": ("asinh", -0.7)}
"""Pseudo-op -> (Arith method, a sample argument): the routines float64 counts as one op."""


@dataclass
class KernelStats:
    """Cycles per call of one kernel: calls, min, max and total (mean = total / calls)."""

    calls: int = 0
    min: int = 0
    max: int = 0
    total: int = 0

    @property
    def mean(self) -> float:
        """Mean cycles per call."""
        return self.total / self.calls if self.calls else 0.0

    def add(self, cycles: int, n: int = 1) -> None:
        """Record ``n`` calls of ``cycles`` each."""
        if n <= 0:
            return
        self.min = cycles if not self.calls else min(self.min, cycles)
        self.max = max(self.max, cycles)
        self.calls += n
        self.total += n * cycles


@lru_cache(maxsize=None)
def _mix(op: str) -> tuple:
    ar = make_arith("c3x")
    method, arg = ROUTINES[op]
    getattr(ar, method)(ar.load(ar.encode(arg)))
    ar.counts["LDF"] -= 1
    return tuple(sorted((+ar.counts).items()))


def routine_mix(op: str) -> Counter:
    """The instruction mix of the firmware routine behind pseudo-op ``op`` (e.g. 'RECIP')."""
    return Counter(dict(_mix(op)))


def expand(counts: Mapping[str, int]) -> Counter:
    """``counts`` with every pseudo-op replaced by its routine's mix."""
    out = Counter({m: n for m, n in counts.items() if m not in ROUTINES})
    for op in set(counts) & set(ROUTINES):
        out.update({m: n * counts[op] for m, n in routine_mix(op).items()})
    return out


def bus_charges(region: Region, reads: int, writes: int) -> Counter:
    """Extra-cycle mnemonics of ``reads`` + ``writes`` word accesses to ``region``.

    Parameters
    ----------
    region : Region
        Where the words live; only ``kind == 'external'`` costs extra.
    reads, writes : int
        Word accesses (per stream).
    """
    if region.kind != "external" or not reads + writes:
        return Counter()
    t = region.transfers()
    out = Counter({"WAIT": (reads + writes) * t * region.wait_states, "XWRITE": writes * t,
                   "XBUS": (reads + writes) * (t - 1)})
    return +out


class Ledger:
    """Prices kernel calls (modelled cycles where a kernel has a schedule, :meth:`model`) and
    keeps per-kernel statistics.

    Parameters
    ----------
    homes : mapping
        Kernel name -> the Region of its home array.
    stack : Region
        Where the stack was placed.
    scratch : mapping, optional
        Kernel name -> the Region of its scratch array, for a kernel whose stored words are
        not in its home array (the recall: ``sonfin_scratch``); its writes are charged there.
    literals : mapping, optional
        Kernel name -> the Region of the code's literal constants it reads, where they are
        not in its home array (the recall's routine coefficients: ``sonfin_constants``):
        where its modelled schedule reads them.
    home_reads : mapping, optional
        Kernel name -> how many of a call's reads are of its home array, for a kernel with a
        scratch array (the recall: its table words, dsp.sonfin.SonfinWords.table_reads); its
        other reads are charged at the scratch's region (its stored words read back, and its
        literal constants: at the scratch's too).  Without it every read is the home's.
    """

    def __init__(self, homes: Mapping[str, Region], stack: Region,
                 scratch: Mapping[str, Region] | None = None,
                 literals: Mapping[str, Region] | None = None,
                 home_reads: Mapping[str, int] | None = None) -> None:
        self.homes = dict(homes)
        self.stack = stack
        self.scratch = dict(scratch or {})
        self.literals = dict(literals or {})
        self.home_reads = dict(home_reads or {})
        self.kernels: dict[str, KernelStats] = {}
        self.seen: set[str] = set()
        self.schedules: dict[str, tuple[Counter, int]] = {}

    def model(self, kernel: str, base: Mapping[str, int], cycles: int) -> None:
        """Price ``kernel``'s calls by its modelled schedule: a call whose mix holds ``base``
        (the scheduled stream's mnemonics, firmware_model.schedule.traced) costs ``cycles`` for
        that part, the rest of its mix priced alone."""
        self.schedules[kernel] = (Counter(base), int(cycles))

    def price(self, kernel: str, counts: Mapping[str, int]) -> int:
        """Cycles of one call of ``kernel`` with instruction mix ``counts`` (not recorded)."""
        counts = expand(counts)
        self.seen.update(counts)
        mix, scheduled = Counter(counts), 0
        base, modelled = self.schedules.get(kernel, (None, 0))
        if base is not None and not base - mix:
            mix, scheduled = mix - base, modelled
        return scheduled + cycles_of(mix) + cycles_of(self.memory(kernel, counts))

    def memory(self, kernel: str, counts: Mapping[str, int]) -> Counter:
        """The bus-charge mnemonics of a call's memory accesses: its reads at the home array
        (those beyond ``home_reads`` at the scratch's), its writes at the scratch array where
        it has one (else the home), and the stack's."""
        home = self.homes[kernel]
        written = self.scratch.get(kernel, home)
        get = lambda names: sum(counts.get(m, 0) for m in names)   # noqa: E731
        reads = get(_READS)
        at_home = min(reads, self.home_reads.get(kernel, reads))
        return (bus_charges(home, at_home, 0)
                + bus_charges(written, reads - at_home, get(_WRITES))
                + bus_charges(self.stack, get(_STACK_READS), get(_STACK_WRITES)))

    def charge(self, kernel: str, counts: Mapping[str, int], *, calls: int = 1) -> int:
        """Price a call and record ``calls`` such calls in the kernel's statistics; returns the
        cycles of one."""
        cycles = self.price(kernel, counts)
        self.kernels.setdefault(kernel, KernelStats()).add(cycles, calls)
        return cycles
