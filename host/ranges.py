"""Range analysis: every variable the float64 firmware stores, by name, and a Q format for each.

A fixed-point engineer's first step (docs/arithmetic-fixed.md, "Range analysis and proposed
formats"): run the float design -- here the firmware model itself (firmware_model.program,
the same kernels, counting path, hardware front end as ``rotorfdi run``) in float64 -- over
representative recordings and collect each stored variable's range.

The variables are the firmware's named words (firmware_model.per_variable: ``array.word``,
how each store and reciprocal is named), observed by running the firmware with a logging
float64 format and :class:`~firmware_model.per_variable.WordProbe` as its probe.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from dsp.formats.fixed import QFormat
from dsp.formats.ieee_arith import Float64Arith
from firmware_model.per_variable import LoggedFixed, LoggingArith, WordProbe

__all__ = ["WORDS", "PERCENTILE", "DEFAULT_GUARD", "VariableRange", "Proposal", "Replay", "record",
           "replay_fixed", "collect_ranges", "FIXED_FORMATS", "WORKING_WORD", "VariableFormats",
           "variable_formats", "needs", "replay_float64", "sqnr_db", "FEATURE_PREFIXES",
           "check_word",
           "integer_bits", "propose", "summarize"]

WORDS = (16, 24, 32)
"""Word lengths a proposal is made for."""
PERCENTILE = 99.99
"""The high percentile of |x| reported beside the maximum."""
DEFAULT_GUARD = 3
"""Guard bits of a proposal unless told: the fewest that held every recall record of the paper
protocol's design seed 2 at 32 bits (2 left 5 saturations; docs/results.md, "Fixed point")."""


@dataclass(frozen=True)
class VariableRange:
    """One variable's magnitudes over the run: ``count`` values, the largest |x|, the
    :data:`PERCENTILE` of |x|, the smallest nonzero |x| (None when always zero) and whether it
    took both signs."""

    name: str
    count: int
    max_abs: float
    p_high: float
    min_nonzero: float | None
    signed: bool

    @property
    def dynamic_bits(self) -> float | None:
        """log2(max |x| / min nonzero |x|): the bits one fixed format must span."""
        return None if self.min_nonzero is None else math.log2(self.max_abs / self.min_nonzero)


@dataclass(frozen=True)
class Proposal:
    """The Q format proposed for a variable at ``word`` bits with ``guard`` guard bits.

    ``int_bits`` = ceil(log2 max|x|) + 1 (sign) + guard, ``frac`` = word - int_bits;
    ``headroom`` = int_bits - 1 - log2 max|x| (>= guard); ``resolution_bits`` = log2(min
    nonzero |x| / lsb): the bits the smallest value keeps (negative: it rounds to 0);
    ``fits`` False when the dynamic range exceeds word - guard bits: one fixed format cannot
    hold the variable (block floating point, or a normalised reciprocal with an exponent).
    """

    range: VariableRange
    word: int
    guard: int
    int_bits: int | None
    frac: int | None
    headroom: float | None
    resolution_bits: float | None
    fits: bool

    @property
    def qformat(self) -> str:
        """``Qm.n`` (m counts the sign; either may be negative), or 'zero' when always 0."""
        return "zero" if self.int_bits is None else f"Q{self.int_bits}.{self.frac}"

    @property
    def lsb(self) -> Fraction | None:
        """The weight of the last bit, 2**-frac, exactly."""
        return None if self.frac is None else Fraction(2) ** -self.frac


def integer_bits(max_abs: float) -> int:
    """ceil(log2 max_abs) for max_abs > 0, exactly (frexp: no rounding of the logarithm)."""
    m, e = math.frexp(max_abs)            # max_abs = m 2**e, m in [0.5, 1)
    return e - 1 if m == 0.5 else e


def check_word(word: int, guard: int) -> None:
    """ValueError unless ``word`` is one of :data:`WORDS` and 0 <= ``guard`` <= word - 2."""
    if word not in WORDS:
        raise ValueError(f"--word must be one of {', '.join(map(str, WORDS))}, got {word}")
    if not 0 <= guard <= word - 2:
        raise ValueError(f"--guard must be 0..{word - 2} for {word}-bit words, got {guard}")


def propose(r: VariableRange, *, word: int = 32, guard: int = DEFAULT_GUARD) -> Proposal:
    """The Q format of ``r`` at ``word`` bits (16, 24 or 32) with ``guard`` guard bits."""
    check_word(word, guard)
    if r.max_abs == 0:
        return Proposal(r, word, guard, None, None, None, None, True)
    m = integer_bits(r.max_abs) + 1 + guard
    frac = word - m
    resolution = math.log2(r.min_nonzero) + frac
    return Proposal(r, word, guard, m, frac, m - 1 - math.log2(r.max_abs), resolution,
                    r.dynamic_bits <= word - guard)


FIXED_FORMATS = {"fixed16": 16, "fixed24": 24, "fixed32": 32}
"""``rotorfdi train --format`` names of the per-variable formats -> their word length."""
WORKING_WORD = 64
"""The registers' word: a hi:lo pair of 32-bit registers (dsp.formats.fixed's 64-bit formats)."""


@dataclass(frozen=True)
class VariableFormats:
    """The formats of a fixed-point design: the ``working`` format of the registers (64 bits,
    as many integer bits as the largest variable's proposal, so every register has the guard
    bits too), the per-variable ``formats`` (firmware_model.tables.VarFormat), the
    ``normalised`` ones (name, why one Q format of the word cannot hold it) and the variables
    always ``zero``."""

    working: QFormat
    formats: tuple
    normalised: tuple
    zero: tuple


def variable_formats(ranges: dict, *, word: int, guard: int) -> VariableFormats:
    """Propose each variable's format (:func:`propose`) and the working format.

    A variable of one sign whose dynamic range exceeds word - guard bits (the UD diagonal,
    M2/n, a reciprocal) gets a normalised word -- a word-bit mantissa with its own exponent,
    dsp.formats.fixed.Normalised; :func:`needs` says why -- whatever its integer bits; every other
    variable gets its Q format, and ValueError names the variable and its range when its
    integer and guard bits exceed the word.  One taking both signs keeps its Q format (its
    smallest |x| are zero crossings, not a scale).
    """
    from firmware_model.tables import VarFormat
    check_word(word, guard)
    props = [propose(r, word=word, guard=guard) for r in ranges.values()]
    for p in props:
        if p.int_bits is not None and p.int_bits > word and not needs(p):
            raise ValueError(f"{p.range.name}: max |x| {p.range.max_abs:.6g} needs "
                             f"{p.int_bits} integer bits with {guard} guard bits, more than a "
                             f"{word}-bit word")
    top = max((p.int_bits for p in props if p.int_bits is not None), default=1)
    working = QFormat(WORKING_WORD, WORKING_WORD - top)
    formats, normalised = [], []
    for p in props:
        if p.int_bits is None:
            continue
        why = needs(p)
        formats.append(VarFormat(p.range.name, QFormat(word, p.frac), p.range.max_abs,
                                 normalised=bool(why)))
        if why:
            normalised.append((p.range.name, why))
    return VariableFormats(working, tuple(formats), tuple(normalised),
                           tuple(p.range.name for p in props if p.int_bits is None))


def needs(p: Proposal) -> str:
    """Why one Q format of the word cannot hold the variable -- it keeps one sign over more
    dynamic range than word - guard bits, so it gets a normalised word (docs/arithmetic-fixed.md
    §11); empty when a Q format can."""
    if p.fits or p.range.signed:          # a signed one's small |x| are zero crossings
        return ""
    what = ("a reciprocal" if "recip" in p.range.name or p.range.name.endswith("inv_n")
            else "block floating point")
    return (f"{p.range.dynamic_bits:.1f} bits of dynamic range, more than {p.word} - "
            f"{p.guard} guard bits: {what}")


def summarize(name: str, values: np.ndarray) -> VariableRange:
    """The :class:`VariableRange` of ``values`` (any shape, float64)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    mag = np.abs(v)
    nz = mag[mag > 0]
    return VariableRange(name, int(v.size), float(mag.max()),
                         float(np.percentile(mag, PERCENTILE)),
                         float(nz.min()) if nz.size else None,
                         bool(np.any(v > 0) and np.any(v < 0)))


# ---- running the firmware ------------------------------------------------------------------
class _Recorder(LoggingArith, Float64Arith):
    """float64, logged (firmware_model.per_variable names what it logs)."""


def record(recordings, tables) -> tuple[dict[str, list], int]:
    """Run the float64 firmware (``tables``: loaded NetworkTables) over ``recordings``.

    Returns ({name: the values of each store, one flat array per kernel call}, kernel calls
    whose scratch could not be named: rare paths).  Recordings of equal length run as one
    batch, as ``rotorfdi run`` does (hardware front end, default settling time); every sample
    is recorded, the start-up transient included.
    """
    run = _replay(recordings, tables, "float64", _Recorder)
    return run.values, run.unnamed


@dataclass
class Replay:
    """A recorded run: ``values`` as :func:`record` gives them (decoded to float64), the
    ``decisions`` of each recording's windows, the saturations of each named store
    (``overflows``; fixed point only), the kernel calls whose scratch was not named and the
    overflows of the working format's own ops (``working_overflows``)."""

    values: dict
    decisions: list
    overflows: dict
    unnamed: int
    working_overflows: int


def replay_fixed(recordings, tables, working: QFormat,
                 formats: dict[str, QFormat]) -> Replay:
    """The firmware in fixed point over ``recordings``: every register in ``working``, every
    named word requantized through its variable's format in ``formats`` where its kernel hands
    it back (FixedArith.requantize: a scratch word reloaded within the same kernel call is
    read at working precision); names and batches as :func:`record`."""
    return _replay(recordings, tables, str(working).lower(),
                   lambda: LoggedFixed(working, formats=formats))


def replay_float64(recordings, tables) -> Replay:
    """:func:`record`'s float64 run with its window decisions (the reference of a fixed
    replay)."""
    return _replay(recordings, tables, "float64", _Recorder)


FEATURE_PREFIXES = ("window.mean.", "window.std.", "orders.amp", "orders.nonsync",
                    "orders.crest", "orders.band_rms", "orders.kurt")
"""The window-end feature words among the variables (what SONFIN's selection reads from)."""


def sqnr_db(reference: dict, values: dict, names=None) -> dict:
    """10 log10(sum x^2 / sum (x_fixed - x)^2) per variable (``names``, default all) over
    every stored value: None when the two are identical, -inf when only the fixed one is
    nonzero."""
    out = {}
    for n in names if names is not None else reference:
        x = np.concatenate(reference[n])
        e = np.concatenate(values[n]) - x
        noise, signal = float(np.sum(e * e)), float(np.sum(x * x))
        out[n] = None if noise == 0 else (10 * math.log10(signal / noise) if signal > 0
                                          else -math.inf)
    return out


def _replay(recordings, tables, fmt: str, make_ar) -> Replay:
    from firmware_model.target import Target, TargetConfig, TargetRun
    target = Target(TargetConfig(fmt=fmt, engine="counting"))
    target.boot(tables)
    groups: dict[int, list] = defaultdict(list)
    for i, r in enumerate(recordings):
        groups[len(r.y1)].append(i)
    values: dict[str, list] = defaultdict(list)
    decisions, overflows, unnamed, working = {}, defaultdict(int), 0, 0
    for idx in groups.values():
        group = [recordings[i] for i in idx]
        run = TargetRun(target, tables.config, group, tuple(range(len(group))), None, None)
        fw = run.firmware(len(group))
        fw.ar = make_ar()           # the same format the state was encoded in at construction
        fw.probe = probe = WordProbe(fw)
        y1, y2, pulse, timing = run.inputs(group)
        outs = []
        for k in range(y1.shape[0]):
            out = fw.sample(y1[k], y2[k], pulse[k], timing[k])[1]
            if out is not None and out.decision is not None:
                outs.append(out.decision)
        for n, v in probe.values.items():
            values[n] += v
        named = getattr(fw.ar, "var_overflows", {})
        for n, c in named.items():
            overflows[n] += c
        working += fw.ar.events["overflow"] - sum(named.values())
        for j, i in enumerate(idx):
            decisions[i] = [d[j] for d in outs]
        unnamed += probe.unnamed
    return Replay(dict(values), [np.array(decisions[i], dtype=np.int64)
                                 for i in range(len(recordings))], dict(overflows), unnamed,
                  working)


def collect_ranges(recordings, tables) -> tuple[dict[str, VariableRange], int]:
    """:func:`record`, each variable summarised: (ranges by name in the order first stored,
    kernel calls whose scratch could not be named)."""
    values, unnamed = record(recordings, tables)
    return {n: summarize(n, np.concatenate(v)) for n, v in values.items()}, unnamed
