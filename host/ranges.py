"""Range analysis: every variable the float64 firmware stores, by name, and a Q format for each.

A fixed-point engineer's first step (docs/arithmetic-fixed.md, "Range analysis and proposed
formats"): run the float design -- here the firmware model itself (firmware_model.program,
the same kernels, counting path, hardware front end as ``rotorfdi run``) in float64 -- over
representative recordings and collect each stored variable's range.

How the variables are observed, without touching the kernels: the firmware runs on
:class:`_Recorder`, a Float64Arith whose ``store`` and ``recip`` also log what they produce
(the values are float64's own, bit for bit), and its ``probe`` hook hands over each kernel's
result.  A logged store is named by identity when the word is one the firmware keeps under a
name -- the compiled path's state names (dsp.chain_fast.chain_words: ``svf.y1.2``,
``rls0.theta1``, ``rls0.p4``; dsp.keyphasor state fields) or a kernel's output -- and
otherwise by the kernel's documented schedule of scratch spills (:func:`_scratch`: the RLS's
h, or f and k for the UD form; SONFIN's layer words x_s, u, q, s), checked by count.
Reciprocals are registers, named by the same schedules (:func:`_recips`): the RLS's
denominator and its reciprocal (for the UD form each alpha_j and 1/alpha_j, alpha_d being the
denominator), 1/n of the window, the keyphasor's 1/period, SONFIN's 1/sum.

Names are ``array.word``: the firmware array (firmware_model.program.HOMES) and the word.
The regressors are words named elsewhere: CT psi_i = (chain.svf.y{i}.2, chain.svf.y{i}.1,
chain.svf.uc.0, chain.svf.us.0), DT psi_i = (chain.lag.y{i}_1, chain.lag.y{i}_2, chain.f1,
chain.f2).  Window-end features are window.mean.*, window.std.* and the orders' amplitude and
signal words.  SONFIN layers are one variable each (all rules / memberships alike).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from dsp.arith_fixed import FixedArith
from dsp.arith_float import Float64Arith
from dsp.fixed import QFormat

__all__ = ["WORDS", "PERCENTILE", "VariableRange", "Proposal", "Replay", "record",
           "replay_fixed", "collect_ranges", "FIXED_FORMATS", "WORKING_WORD", "VariableFormats",
           "variable_formats", "needs", "replay_float64", "sqnr_db", "FEATURE_PREFIXES",
           "check_word",
           "integer_bits", "propose", "summarize"]

WORDS = (16, 24, 32)
"""Word lengths a proposal is made for."""
PERCENTILE = 99.99
"""The high percentile of |x| reported beside the maximum."""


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


def propose(r: VariableRange, *, word: int = 32, guard: int = 2) -> Proposal:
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
"""The registers' word: a hi:lo pair of 32-bit registers (dsp.fixed's 64-bit formats)."""


@dataclass(frozen=True)
class VariableFormats:
    """The formats of a fixed-point design: the ``working`` format of the registers (64 bits,
    as many integer bits as the largest variable's proposal, so every register has the guard
    bits too), the per-variable ``formats`` (firmware_model.tables.VarFormat, the ones one
    fixed format cannot hold at the word length in the working format) and the names of those
    ``kept`` in the working format with what they need, and the variables always ``zero``."""

    working: QFormat
    formats: tuple
    kept: tuple
    zero: tuple


def variable_formats(ranges: dict, *, word: int, guard: int) -> VariableFormats:
    """Propose each variable's format (:func:`propose`) and the working format.

    ValueError naming the variable and its range when ``word`` bits cannot hold even its
    integer bits and guard bits (int_bits > word); a variable of one sign whose dynamic range
    exceeds word - guard bits is kept in the working format (``kept``: name, what it needs:
    block floating point or a normalised reciprocal, :func:`needs`); one taking both signs
    gets its format (its smallest |x| are zero crossings, not a scale).
    """
    from firmware_model.tables import VarFormat
    check_word(word, guard)
    props = [propose(r, word=word, guard=guard) for r in ranges.values()]
    for p in props:
        if p.int_bits is not None and p.int_bits > word:
            raise ValueError(f"{p.range.name}: max |x| {p.range.max_abs:.6g} needs "
                             f"{p.int_bits} integer bits with {guard} guard bits, more than a "
                             f"{word}-bit word")
    top = max((p.int_bits for p in props if p.int_bits is not None), default=1)
    working = QFormat(WORKING_WORD, WORKING_WORD - top)
    formats, kept = [], []
    for p in props:
        if p.int_bits is None:
            continue
        if p.fits or p.range.signed:      # a signed one's small |x| are zero crossings
            formats.append(VarFormat(p.range.name, QFormat(word, p.frac), p.range.max_abs))
        else:
            formats.append(VarFormat(p.range.name, working, p.range.max_abs))
            kept.append((p.range.name, needs(p)))
    return VariableFormats(working, tuple(formats), tuple(kept),
                           tuple(p.range.name for p in props if p.int_bits is None))


def needs(p: Proposal) -> str:
    """What a variable one fixed format cannot hold needs (docs/arithmetic-fixed.md §9);
    empty when it fits."""
    if p.fits:
        return ""
    if "recip" in p.range.name or p.range.name.endswith("inv_n"):
        return "needs a normalised reciprocal"
    if p.range.signed:
        return "crosses zero: |x| below the lsb rounds to 0"
    return "needs block floating point"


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
class _Logging:
    """A format that also logs each store (a fresh array, so identity names it) and each
    reciprocal (its argument and result) until :meth:`take`."""

    def __init__(self, *args, **kw) -> None:
        super().__init__(*args, **kw)
        self.stores: list = []
        self.recips: list = []

    def store(self, v):
        w = np.array(super().store(v))
        self.stores.append(w)
        return w

    def recip(self, a):
        r = super().recip(a)
        self.recips.append((a, r))
        return r

    def take(self) -> tuple[list, list]:
        """The stores and reciprocals logged since the last call."""
        out = self.stores, self.recips
        self.stores, self.recips = [], []
        return out


class _Recorder(_Logging, Float64Arith):
    """float64, logged."""


class _FixedRecorder(_Logging, FixedArith):
    """Fixed point with per-variable formats, logged: the probe requantizes each named word
    through its variable's format (FixedArith.requantize) where the kernel hands it back."""


class _Probe:
    """The firmware's probe: names each kernel's words and keeps their values."""

    def __init__(self, fw) -> None:
        from host.features import SIGNAL_LANES, coefficient_names
        from dsp.orders import amplitude_names, product_names
        from dsp.signal_stats import SIGNAL_NAMES
        self.fw = fw
        coef = coefficient_names(fw.fdi.model, fw.fdi.forcing_lags) if fw.fdi.model == "ct" \
            else ()
        self.coef = coef
        self.lanes = (coefficient_names(fw.fdi.model, fw.fdi.forcing_lags)
                      + (SIGNAL_LANES if fw.fdi.signal else ()))
        self.products = product_names(fw.orders) if fw.n_prod else ()
        self.ends = ((amplitude_names(fw.orders) if fw.n_prod else ())
                     + (SIGNAL_NAMES if fw.fdi.signal else ()))
        self.values: dict[str, list] = defaultdict(list)
        self.unnamed = 0          # kernel calls whose scratch did not follow the schedule

    def __call__(self, kernel: str, result) -> None:
        stores, recips = self.fw.ar.take()
        named = self._named(kernel, result)
        known = {id(w) for _, w in named} | {id(w.base) for _, w in named
                                              if isinstance(w, np.ndarray) and w.base is not None}
        anon = [w for w in stores if id(w) not in known]
        names = _scratch(kernel, self.fw)
        if len(anon) == len(names):
            named += [(n, w) for n, w in zip(names, anon) if n is not None]
        else:                     # a rare path (an RLS reset re-stores P): counted, not named
            self.unnamed += 1
        if isinstance(self.fw.ar, FixedArith):       # the words, not the registers below
            for name, w in named:
                w[...] = self.fw.ar.requantize(w, name)
        rnames = _recips(kernel, self.fw)
        if len(recips) != len(rnames):
            raise RuntimeError(f"{kernel}: {len(recips)} reciprocals, the schedule names "
                               f"{len(rnames)}: host/ranges.py must follow the kernel")
        for (arg, res), (an, rn) in zip(recips, rnames):
            named += ([(an, arg)] if an else []) + [(rn, res)]
        ar = self.fw.ar
        for name, w in named:
            self.values[name].append(np.asarray(ar.decode(w), dtype=np.float64).ravel())

    def _named(self, kernel: str, result) -> list:
        """(name, word) of the words the firmware keeps under a name after ``kernel``."""
        fw = self.fw
        if kernel in ("acquire", "keyphasor"):
            out = [(f"{'io' if kernel == 'acquire' else 'keyphasor'}.{k}", w)
                   for k, w in result.items()]
            if kernel == "keyphasor":
                from dsp.chain_fast import KEYPHASOR_WORDS
                out += [(f"keyphasor.{f}", getattr(fw.kp, f)) for f in KEYPHASOR_WORDS]
                if fw.fdi.signal:
                    out.append(("keyphasor.parity", fw.kp_parity))
            return out
        if kernel == "chain":
            from dsp.chain_fast import chain_words
            out = [(f"chain.{k}", w) for k, w in chain_words(fw.chain).items()
                   if not k.endswith((".resets", ".bad"))]
            return out + [(f"chain.eps{i}", w) for i, w in enumerate(fw.chain["eps"])]
        if kernel == "coefficients":
            return [(f"coefficients.{n}", w) for n, w in zip(self.coef, result)]
        if kernel == "orders":
            return [(f"orders.{n}", w) for n, w in zip(self.products, result)]
        if kernel == "window":
            out = _lanes("window.mean", self.lanes, fw.win.mean) + \
                _lanes("window.s", self.lanes, fw.win.s)
            if fw.n_prod:
                out += _lanes("orders.mean", self.products, fw.prod_mean)
            if fw.n_range:
                out += _lanes("orders.hi", ("eps1", "eps2"), fw.eps_hi) + \
                    _lanes("orders.lo", ("eps1", "eps2"), fw.eps_lo)
            return out
        if kernel == "window_finish":
            return _lanes("window.std", self.lanes, result[1])
        if kernel == "amplitudes":
            return [(f"orders.{n}", w) for n, w in zip(self.ends, result)]
        if kernel == "sonfin":
            return [("sonfin.y", w) for w in result.scores] + \
                [("sonfin.F", w) for w in result.firing]
        return []


def _lanes(prefix: str, names, word) -> list:
    """(prefix.lane, row) of a lane-stacked word (L, B); each row's base is the stored word."""
    return [(f"{prefix}.{n}", word[i]) for i, n in enumerate(names)]


def _rls_scratch(i: int, r) -> tuple:
    """The RLS's scratch spills in store order (dsp.rls schedule): h_j, or for the UD form
    f_1..f_d-1 then k_i as each column j updates k_0..k_j-1 and stores k_j."""
    d = r.dim
    if r.form == "conventional":
        return tuple(f"chain.rls{i}.h{j}" for j in range(d))
    f = tuple(f"chain.rls{i}.f{j}" for j in range(1, d))
    return f + tuple(f"chain.rls{i}.k{m}" for j in range(d) for m in range(j + 1))


def _scratch(kernel: str, fw) -> tuple:
    """Names of ``kernel``'s stores not kept under a name, in store order (None: a cleared
    word, 0)."""
    if kernel == "chain":
        lead = ("chain.f1", "chain.f2") if fw.fdi.model == "dt" and not fw.fdi.forcing_lags \
            else ()
        return lead + sum((_rls_scratch(i, r) for i, r in enumerate(fw.chain["rls"])), ())
    if kernel == "coefficients":
        return ("coefficients.e_1", "coefficients.e_2")   # each probe's e before the mean
    if kernel == "window_finish":
        return (None,)
    if kernel == "amplitudes":
        return (None,) * fw.n_prod
    if kernel == "sonfin":
        net = fw.net
        n = net.n_inputs
        return (("sonfin.x_s",) * (n if net.offset is not None else 0)
                + ("sonfin.u",) * (n if net.lt is not None else 0)
                + ("sonfin.q",) * len(net.centre) + ("sonfin.s",) * len(net.rule_mf))
    return ()


def _recips(kernel: str, fw) -> tuple:
    """(argument name or None, result name) of ``kernel``'s reciprocals, in call order."""
    if kernel == "keyphasor":
        return ((None, "keyphasor.recip_period"), (None, "keyphasor.recip_span"))
    if kernel == "chain":
        out = ()
        for i, r in enumerate(fw.chain["rls"]):
            if r.form == "conventional":
                out += ((f"chain.rls{i}.den", f"chain.rls{i}.recip_den"),)
            else:
                out += tuple((f"chain.rls{i}.alpha{j}", f"chain.rls{i}.recip_alpha{j}")
                             for j in range(1, r.dim + 1))
        return out
    if kernel == "window":
        return ((None, "window.inv_n"),)
    if kernel == "amplitudes" and fw.fdi.signal:
        return ((None, "orders.recip_std(eps1)"), (None, "orders.recip_std(eps2)"))
    if kernel == "sonfin":
        return ((None, "sonfin.recip_sum"),)
    return ()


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
                   lambda: _FixedRecorder(working, formats=formats))


def replay_float64(recordings, tables) -> Replay:
    """:func:`record`'s float64 run with its window decisions (the reference of a fixed
    replay)."""
    return _replay(recordings, tables, "float64", _Recorder)


FEATURE_PREFIXES = ("window.mean.", "window.std.", "orders.amp", "orders.nonsync",
                    "orders.crest")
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
    from firmware_model.target import Target, TargetConfig, _Run
    target = Target(TargetConfig(fmt=fmt, engine="counting"))
    target.boot(tables)
    groups: dict[int, list] = defaultdict(list)
    for i, r in enumerate(recordings):
        groups[len(r.y1)].append(i)
    values: dict[str, list] = defaultdict(list)
    decisions, overflows, unnamed, working = {}, defaultdict(int), 0, 0
    for idx in groups.values():
        group = [recordings[i] for i in idx]
        run = _Run(target, tables.config, group, tuple(range(len(group))), None, None)
        fw = run._firmware(len(group))
        fw.ar = make_ar()           # the same format the state was encoded in at construction
        fw.probe = probe = _Probe(fw)
        y1, y2, pulse, timing = run._inputs(group)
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
