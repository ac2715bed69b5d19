"""Hand-counted lower bounds of the cycles per call of every kernel of the firmware ISR.

The emulated kernels (firmware_model.program) price every primitive alone: each LDF, each
MPYF, each ADDF is one instruction word.  A C3x assembly programmer writing the same
arithmetic by hand would fold the operand loads into memory operands, issue multiplies and adds
as parallel MPYF3||ADDF3 words, put stores in the free slot of a parallel word (xxx||STF,
STF||STF), use repeat loops (RPTS/RPTB: setup only, no per-iteration cost) and inline the
kernels into the ISR.  This module counts that schedule, per kernel, from the kernel's
arithmetic and the configuration (model case, RLS dimension, SVF order and method, lambda,
trace bound, speed unit; the SONFIN's inputs n, membership functions M, rules R, outputs O,
consequent terms T, linear transform), and prices it with :func:`firmware_model.cycles.cycles_of`
-- no cycle number is written here (docs/design.md "Cycle counting").

What every bound assumes (docs/reference/c3x.md):

* the SAME algorithm as the firmware's kernels (dsp/: the symmetric RLS update, Welford, one
  exp per SONFIN rule, data-independent control flow with conditional loads, RND before the
  stores of theta/P/window state, the elementary routines' iteration counts and polynomial
  degrees) -- the bound measures the schedule, not a different algorithm;
* every operand in on-chip RAM (no wait states, docs/reference/c3x.md §7.4), no pipeline conflicts
  (register-group stalls, bank conflicts, docs/reference/c3x.md §7.3), program fetch from the cache
  -- but for the ADC and the host-link FIFO on IOSTRB, whose words exist only on the device:
  their bus cycles (a read 1 + w, a write 2 + w, §7.4) are in the bound (:func:`_io`);
* operand loads free: the C3x's 3-operand and parallel forms read memory operands in the same
  cycle (docs/reference/c3x.md §7.2); addressing (AR updates, index tables) free,
  as in the emulation;
* :func:`words`: a parallel word holds one MPYF3 and one ADDF3/SUBF3, or one operation and
  one STF/STI, or two stores (docs/reference/c3x.md §7.2: one word, 1 cycle) -- dependencies
  between the operations are ignored, which is what makes it a bound;
* RND, CMPF, CMPI, LDFcond, LDIcond have no parallel form (docs/reference/c3x.md §7.2:
  single-cycle class);
* loops whose trip count comes from the tables (the SONFIN's n, M, R, O) are repeat loops:
  RPTS (one-word body) or RPTB, 4 cycles of setup per entry, 0 per iteration
  (docs/reference/c3x.md §7.1, §7.2); loops fixed by the model case (RLS d, the two probes,
  the C coefficient lanes) and the SVF rows (order m <= tables.MAX_SVF_ORDER: straight code
  per order, :func:`_svf`) are straight-line code;
* the elementary routines (recip, rsqrt, sqrt, exp, log, sin/cos) are serial chains (each
  Newton-Raphson or Horner step needs the last), counted step by step as dsp.formats.elementary
  computes them (its exponent split and 2^n scaling, iteration counts, degrees and range
  checks), in the structures of docs/reference/c3x.md §8 -- a check the firmware makes twice on
  the same flags counted once;
* no CALL/RETS: the kernels are inlined into the ISR, as the firmware is (each kernel has one
  call site).

So ``bound <= emulated cycles`` for every kernel call on on-chip memory (tests/test_lower_bound.py
holds that on real c3x runs), and the ratio says how far the emulated schedule is from
hand-optimal.  docs/firmware.md "Hand-counted lower bounds" tabulates the formulas and values.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

from dsp import rotor_models as rm
from dsp.band import MOMENT_NAMES
from dsp.formats import elementary
from dsp.orders import harmonics, lane_names
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.accounting import bus_charges
from firmware_model.cycles import cycles_of
from firmware_model.hostlink import record_words
from firmware_model.memmap import C32_MAP, DEVICE_ADDRESSES, Region, region_of
from firmware_model.program import HOMES, RANGE_LANES
from firmware_model.tables import FdiConfig, n_window_lanes, tracked_orders

__all__ = ["Bound", "KERNELS", "words", "matvec", "recip", "rsqrt", "sqrt", "exp", "sincos",
           "kernel_bounds", "table_bounds"]

KERNELS = ("isr", "adc", "acquire", "keyphasor", "chain", "band", "coefficients", "orders",
           "rails",
           "window", "window_finish", "amplitudes", "sonfin", "decision", "hostlink", "photo_isr")
"""The kernels of the firmware ISR, as firmware_model.program charges them."""



@dataclass(frozen=True)
class Bound:
    """A kernel's hand schedule: instruction words by mnemonic and the formula behind them."""

    kernel: str
    mix: Counter = field(repr=False)
    formula: str

    @property
    def cycles(self) -> int:
        """Cycles of the schedule (cycles.OP_COSTS)."""
        return cycles_of(self.mix)


def _c(**kw) -> Counter:
    return Counter({k.replace("__", "||"): v for k, v in kw.items() if v})


_LOGIC = ("AND", "OR", "FIX")
"""Ops with an integer result but no I suffix (their parallel forms store with STI: AND3||STI,
OR3||STI, FIX||STI)."""


def words(*, mpy: int = 0, add: int = 0, store: int = 0, alu: Mapping[str, int] | None = None,
          single: Mapping[str, int] | None = None, pair: str = "STF||STF") -> Counter:
    """The fewest instruction words issuing ``mpy`` MPYF, ``add`` ADDF/SUBF, ``store`` stores,
    the ``alu`` ops (one with a ||STF form: LDF, FLOAT, FIX, ABSF, NEGF, ADDI, SUBI) and the
    ``single`` ops (no parallel form), every operand load folded into a memory operand.
    (Integer ops -- LDI, ADDI, SUBI, NEGI, AND, OR -- take the STI slot: LDI||STI, AND3||STI.)

    min(mpy, add) MPYF3||ADDF3 words; each remaining multiply, add or alu op takes a word with
    a free store slot (MPYF3||STF, ADDF3||STF, FLOAT||STF, ADDI||STI ...); stores left over go
    two per word (``pair``: STF||STF or STI||STI) [docs/reference/c3x.md §7.2].
    Without alu ops that is max(mpy, add, ceil((mpy + add + store) / 2)) words; each alu op
    adds a word (with a store slot), each single op a word.  Operand dependencies are ignored,
    which is what makes it a bound.
    """
    pairs = min(mpy, add)
    mix = Counter({"MPYF||ADDF": pairs})
    left = store
    lone = [("MPYF", mpy - pairs), ("ADDF", add - pairs), *dict(alu or {}).items()]
    for op, n in lone:
        slot = min(n, left)
        left -= slot
        mix[f"{op}||{'STI' if op.endswith('I') or op in _LOGIC else 'STF'}"] += slot
        mix[op] += n - slot
    mix[pair] += left // 2
    mix[pair.split("||")[0]] += left % 2      # an odd store alone: its word is the same
    mix.update(dict(single or {}))
    return +mix


def matvec(rows: int, cols: int) -> Counter:
    """y = A x, ``rows`` x ``cols`` (both table counts), A and x in memory: each row a dot
    product by RPTS, the rows a DBcondD loop.  Per row MPYF3 (the first product into the
    accumulator), MPYF3, RPTS cols-3, (cols-2) x MPYF3||ADDF3, ADDF, STF, DBcondD: cols + 7;
    before the rows LDI of the row counter and the first row's first MPYF3: rows (cols + 7) + 2.

    Not the rows in one RPTB around the rows' RPTS: the C3x has one set of repeat registers
    RS/RE/RC, so repeat loops do not nest (§7.3: an inner loop is straight-line code or a
    DBcondD loop; docs/reference/c3x.md §8 "matrix x vector"), and the row count
    comes from the tables, so the rows cannot be straight-line.  The DBcondD costs 1 and its
    three slots execute [§7.2]: they hold the row's ADDF and STF and the next row's first
    MPYF3 (the last trip's reads a word past A, unused).  The first product goes straight into
    the accumulator (no LDF 0 clear): the same sum, p0 + p1 + ..., in the same order."""
    inner = cols - 2
    row = _c(MPYF=2, RPTS=int(inner > 0), MPYF__ADDF=inner, ADDF=1, STF=1, DBcondD=1)
    return _c(LDI=1, MPYF=1) + Counter({m: n * rows for m, n in row.items()})


def _outer_loop(trips: int) -> Counter:
    """A table-count loop whose body holds a repeat loop: a DBcondD loop (repeat loops do not
    nest, docs/reference/c3x.md §7.3) -- LDI of its counter, a DBcondD per trip (1 cycle; its
    three slots hold the body's last three words, §7.2) -- where a loop without one inside is
    an RPTB (4 cycles once, §7.1)."""
    return _c(LDI=1, DBcondD=trips)


def _off_chip(mix: Counter, region: Region, *, loads: bool = False) -> Counter:
    """``mix`` with its stores (and with ``loads`` its loads and the stack's PUSH / POP) to
    external ``region``: a parallel word with an external operand issues alone (the external
    bus serves one access per cycle, docs/reference/c3x.md §7.3), so every parallel word
    holding such an access splits into its single words; and the bus cycles those accesses
    cost beyond their words at the region's wait states and width (§7.4: a read 1 + w, a write
    2 + w; accounting.bus_charges, as the ledger charges them)."""
    store = ("STF", "STI")
    load = ("LDF", "LDI") if loads else ()
    out, reads, writes = Counter(), 0, 0
    for word, n in mix.items():
        parts = word.split("||")
        ext = [p for p in parts if p in store or p in load]
        if len(parts) == 2 and ext:
            for p in parts:
                out[p] += n
        else:
            out[word] += n
        for p in parts:
            writes += n * (p in store or (loads and p in ("PUSH", "PUSHF")))
            reads += n * (p in load or (loads and p in ("POP", "POPF")))
    return +(out + bus_charges(region, reads, writes))


# ---- elementary routines: serial chains, dsp.formats.elementary's steps, docs/reference/c3x.md §8

_SPLIT_EXP = _c(PUSHF=1, POP=1, ASH=1, AND=1, PUSH=1, POPF=1)
"""v = m 2^e from the float image: PUSHF v, POP (the image as an integer), e by ASH -24, m's
image by AND 0FFFFFFh (exponent 0), PUSH, POPF: 6 [docs/reference/c3x.md §8 "a seed from the
exponent by integer operations"; dsp.formats.elementary's ``split_exp``]."""
_SCALE2 = _c(CMPI=2, LSH=1, STI=1, MPYF=1)
"""v 2^n: n range-checked against +-127 (2 CMPI, branch-free, as the firmware saturates), the
word n << 24 (LSH) stored (STI) and read as the MPYF's memory operand: 5 (``scale2``)."""


def recip() -> Counter:
    """1/v as dsp.formats.elementary.recip computes it: ABSF; split (6); linear seed 24/17 - 8/17 m
    (MPYF, SUBF); y 2^-e (NEGI, scale2 5); each of the RECIP_ITERATIONS Newton steps
    y(2 - v y) = MPYF, SUBRF, MPYF; the range checks: one CMPF of v with 0 sets both the sign's
    N and the zero's Z (the firmware compares twice), after NEGF of y the two conditional loads
    (huge where v = 0, -y where v < 0) [docs/reference/c3x.md §8 "reciprocal": seed + iterations
    x 3 + sign fix]."""
    it = elementary.RECIP_ITERATIONS
    return (_c(ABSF=1) + _SPLIT_EXP + _c(MPYF=1, SUBF=1, NEGI=1) + _SCALE2
            + _c(MPYF=2 * it, SUBF=it) + _c(NEGF=1, CMPF=1, LDFcond=2))


def rsqrt() -> Counter:
    """1/sqrt(v) as dsp.formats.elementary.rsqrt computes it: split (6); an odd exponent's mantissa
    doubled (AND the parity, MPYF by 2, LDFcond) and the exponent halved (SUBI, ASH); linear
    seed c0 + c1 m (MPYF, ADDF) times 2^-e/2 (NEGI, scale2 5); v/2 (MPYF); each of the
    RSQRT_ITERATIONS steps y(1.5 - (v/2) y^2) = MPYF, MPYF, SUBRF, MPYF; huge where v = 0
    (CMPF, LDFcond) [docs/reference/c3x.md §8 "1/sqrt v": seed, iterations x 4]."""
    it = elementary.RSQRT_ITERATIONS
    return (_SPLIT_EXP + _c(AND=1, MPYF=1, LDFcond=1, SUBI=1, ASH=1) + _c(MPYF=1, ADDF=1, NEGI=1)
            + _SCALE2 + _c(MPYF=1) + _c(MPYF=3 * it, SUBF=it) + _c(CMPF=1, LDFcond=1))


def sqrt() -> Counter:
    """sqrt(v) = v * rsqrt(v), 0 where v = 0: rsqrt + the final MPYF; the zero's CMPF and
    LDFcond are rsqrt's, moved after the MPYF (rsqrt's huge at 0 only feeds the product the
    select replaces) [docs/reference/c3x.md §8]."""
    return rsqrt() + _c(MPYF=1)


def exp() -> Counter:
    """e^a: n = FIX(a log2 e) (MPYF, FIX), FLOAT n; r = a - n ln2_hi - n ln2_lo (MPYF,
    MPYF3||SUBF3, SUBF); Horner of the degree len(EXP_COEFFS) - 1 polynomial (MPYF, ADDF per
    degree); p 2^n (scale2 5) [docs/reference/c3x.md §8 "exp"]."""
    deg = len(elementary.EXP_COEFFS) - 1
    return (_c(MPYF=1, FIX=1, FLOAT=1) + _c(MPYF=1, MPYF__SUBF=1, SUBF=1)
            + _c(MPYF=deg, ADDF=deg) + _SCALE2)


def log() -> Counter:
    """ln v: split (6), FLOAT e; t = m - 1 (SUBF); Horner of g(t) (MPYF, ADDF per degree),
    t g (MPYF); e ln2_hi + t g + e ln2_lo (MPYF, MPYF3||ADDF3, ADDF); -huge where v = 0 (CMPF,
    LDFcond) [docs/reference/c3x.md §8 structure, as exp]."""
    deg = len(elementary.LOG_COEFFS) - 1
    return (_SPLIT_EXP + _c(FLOAT=1, SUBF=1) + _c(MPYF=deg, ADDF=deg)
            + _c(MPYF=2, MPYF__ADDF=1, ADDF=1) + _c(CMPF=1, LDFcond=1))


def asinh() -> Counter:
    """asinh v = sign(v) ln(|v| + sqrt(v^2 + 1)): ABSF, v^2 + 1 (MPYF3||ADDF3), sqrt, ADDF,
    log, the sign (CMPF, NEGF, LDFcond)."""
    return _c(ABSF=1, MPYF__ADDF=1, ADDF=1, CMPF=1, NEGF=1, LDFcond=1) + sqrt() + log()


def _turns() -> Counter:
    """a / 2pi to the nearest turn: MPYF 1/2pi, ADDF 0.5, FIX, FLOAT, r = a - k 2pi_hi -
    k 2pi_lo (MPYF, MPYF3||SUBF3, SUBF), t = r / 2pi (MPYF) [docs/reference/c3x.md §8 "sin/cos":
    range reduction]."""
    return _c(MPYF=3, ADDF=1, FIX=1, FLOAT=1, MPYF__SUBF=1, SUBF=1)


def _sin_folded() -> Counter:
    """Fold t to [-1/4, 1/4] (2 x CMPF, SUBF, LDFcond); t^2 (MPYF); Horner in t^2 of the odd
    polynomial, len(SIN_COEFFS) - 1 steps (MPYF, ADDF); times t (MPYF)
    [docs/reference/c3x.md §8]."""
    steps = len(elementary.SIN_COEFFS) - 1
    return _c(CMPF=2, SUBF=2, LDFcond=2) + _c(MPYF=1) + _c(MPYF=steps, ADDF=steps) + _c(MPYF=1)


def sincos() -> Counter:
    """sin and cos of one angle, sharing the turn reduction; cos adds the quarter turn and its
    wrap (ADDF, CMPF, SUBF, LDFcond)."""
    return _turns() + _c(ADDF=1, CMPF=1, SUBF=1, LDFcond=1) + _sin_folded() + _sin_folded()


# ---- the kernels ----------------------------------------------------------------------------

def _isr() -> Bound:
    # TRAP-class entry (5) and RETI (4) [docs/reference/c3x.md §7.5]; the full context as the
    # firmware keeps it, in the cheapest forms: R0-R7 (40 bits: integer and float halves) by
    # STI||STI and STF||STF (two registers per word) and restored by LDF||LDF then LDI||LDI;
    # the 16 other registers (ST, AR0-AR7, IR0, IR1, BK, DP, RS, RE, RC) have no parallel
    # store: PUSH / POP.
    mix = _c(TRAP=1, RETI=1, STF__STF=4, STI__STI=4, LDF__LDF=4, LDI__LDI=4, PUSH=16, POP=16)
    return Bound("isr", mix, "TRAP + RETI + 2 x 8 parallel words (R0-R7) + 2 x 16 PUSH/POP")


def _io(reads: int, writes: int, wait: int) -> Counter:
    """The bus cycles no schedule avoids for ``reads`` + ``writes`` accesses to a device on
    IOSTRB with ``wait`` wait states (the board's memory map; docs/reference/c3x.md §7.4: an
    external read 1 + w cycles, a write 2 + w): the extra cycles beyond the access's own
    instruction word, as the named charges WAIT (w per access) and XWRITE (1 per write)."""
    return _c(WAIT=wait * (reads + writes), XWRITE=writes)


def _adc(wait: int) -> Bound:
    # Two LDI from the ADC on IOSTRB: the external bus carries one access per cycle
    # [docs/reference/c3x.md §7.3], each read 1 + w cycles (§7.4): the ADC's data exist only
    # on the device, so its bus cycles belong to any schedule.
    return Bound("adc", _c(LDI=2) + _io(2, 0, wait), f"2 LDI + 2 x {wait} IOSTRB wait")


def _rails() -> Bound:
    # Per channel (firmware_model.undecided.RAILS_MIX): the hit preset (LDI 0), two compares
    # with the rail codes and two conditional loads of 1 (no parallel forms), the count +=
    # hit (ADDI3, the count a memory operand) with its store in the same word (ADDI||STI);
    # the two channels' presets in one LDI||LDI word.
    mix = _c(LDI__LDI=1, CMPI=4, LDIcond=4, ADDI__STI=2)
    return Bound("rails", mix, "LDI||LDI + 4 CMPI + 4 LDIcond + 2 ADDI||STI")


def _acquire() -> Bound:
    # y1, y2: FLOAT code, MPYF um_per_code, STF; delta: tick count + period (ADDI) - latch
    # (SUBI), FLOAT, MPYF tick, STF; STI tick count, STI flag clear; LDI of the pulse flag.
    mix = words(mpy=3, store=5, alu={"FLOAT": 3, "ADDI": 1, "SUBI": 1}, single={"LDI": 1})
    return Bound("acquire", mix, "words(mpy 3, store 5, alu FLOAT 3 ADDI SUBI) + LDI")


def _keyphasor(cfg: FdiConfig) -> Bound:
    # period' = since + (T - delta) (2 adds); omega' = 2pi / period' (1 mul, recip);
    # span = 0.5 (period' + period) (1 add, 1 mul); domega' = (omega' - omega) / span
    # (1 sub, 1 mul, recip); glitch: period' < 0.75 period (1 mul), glitches + 1 (1 add);
    # pulses + 1 (1 add); since + T (1 add); ds = domega since, phi = since (omega + 0.5 ds),
    # dphi = omega + ds (3 mul, 2 adds); lost: since > 1.5 period (1 mul).  CMPF: glitch
    # (early, valid before), pulses > 3, pulses > 2.5 (shared by domega and valid), lost,
    # pulses > 0.5 (a period needs a pulse before: the first only starts the count; the
    # reciprocals' argument is 1 s until then), pulses > 1.5 (the span's last period, 1 s
    # until the second pulse); LDFcond: glitches, pulses, clamp, omega, domega, period,
    # since, the reciprocals' argument, the span's last period.  Stores: 6 state words + phi, dphi,
    # ddphi.  A speed unit other than 1 rescales dphi, ddphi (2 mul).
    # With ``signal``, the ½X angle (dsp.keyphasor.half_angle): new turn (CMPF), parity
    # toggled (SUBF, LDFcond), phi/2 + pi p (MPYF, MPYF3||ADDF3), parity and angle stored.
    su, h = int(cfg.speed_unit != 1.0), int(cfg.signal)
    mpy, add, store = 8 + 2 * su + 2 * h, 9 + 2 * h, 9 + 2 * h
    mix = words(mpy=mpy, add=add, store=store, single={"CMPF": 7 + h, "LDFcond": 9 + h})
    mix += recip() + recip()
    return Bound("keyphasor", mix, f"words(mpy {mpy}, add {add}, store {store}) + {7 + h} "
                 f"CMPF + {9 + h} LDFcond + 2 recip")


def _rls(d: int, cfg: FdiConfig) -> tuple[Counter, str]:
    """One RLS update of dimension d in the tables' form (dsp.rls): conventional (eqs. 8-11),
    T = d(d+1)/2 entries of P, or Bierman's UD factors."""
    if cfg.rls_form == "ud":
        return _rls_ud(d, cfg)
    t = d * (d + 1) // 2
    lam = int(cfg.lam != 1.0)
    trace = int(bool(cfg.trace_max))
    mpy = (d             # eps = y - psi' theta
           + d * d       # h = P psi (full rows from the upper triangle)
           + d           # den = lam + psi' h
           + d           # g = h / den
           + d           # theta += g eps
           + t * (1 + lam))   # P_ij -= g_i h_j (then / lam)
    add = d + d * (d - 1) + d + d + t + trace * (d - 1)   # same terms; trace(P) if bounded
    store = 1 + d + d + t                                  # eps, h (spill), theta, P
    single = {"RND": d + t,                                # theta and P rounded before STF
              "CMPF": 1 + trace,                           # den > 0; trace(P) > bound
              "LDFcond": 1}                                # den := 1 where bad
    mix = words(mpy=mpy, add=add, store=store, single=single) + recip()
    return mix, (f"RLS d={d}: words(mpy {mpy}, add {add}, store {store}) + {d + t} RND + "
                 f"{1 + trace} CMPF + LDFcond + recip")


def _rls_ud(d: int, cfg: FdiConfig) -> tuple[Counter, str]:
    """Bierman's UD update of dimension d (dsp.rls._ud_update): U unit upper triangular
    (d(d-1)/2 words), D (d words); one reciprocal of alpha_j per column."""
    lam, pairs, trace = int(cfg.lam != 1.0), d * (d - 1) // 2, int(bool(cfg.trace_max))
    mpy = (d             # eps = y - psi' theta
           + pairs       # f = U' psi
           + d + d       # g_j = D_j f_j; alpha_j+1 = alpha_j + f_j g_j
           + 1 + 2 * (d - 1) + lam * (d - 1)   # D_j := D_j alpha_j / alpha_j+1 (/ lam)
           + (d - 1)     # mu = -f_j / alpha_j
           + 2 * pairs   # U_ij += k_i mu; k_i += U_ij g_j
           + 2 * d       # theta += (k / alpha_d) eps
           + trace * (pairs + d))            # trace(U D U') when bounded
    add = d + pairs + d + 2 * pairs + d + trace * (pairs + d - 1)
    store = 1 + (d - 1) + 2 * pairs + d + d + d   # eps, f, U and k, D, k_j, theta
    single = {"RND": pairs + d + d, "CMPF": trace}                # U, D, theta; trace > bound
    mix = words(mpy=mpy, add=add, store=store, alu={"NEGF": d - 1}, single=+Counter(single))
    for _ in range(d):
        mix += recip()
    return mix, (f"UD RLS d={d}: words(mpy {mpy}, add {add}, store {store}, alu NEGF {d - 1}) "
                 f"+ {pairs + 2 * d} RND + {d} recip")


def _svf(cfg: FdiConfig) -> tuple[Counter, str]:
    """One SVF of order m: the state update [Ad Bd] [x; u] (m x (m+1)); bilinear and FOH add the
    output rows [C D] [x; u].  Straight-line rows, not :func:`matvec`'s DBcondD loop: m is a
    tables count but at most tables.MAX_SVF_ORDER, so the firmware can hold straight code for
    each order and pick one at boot (what the modelled schedule issues: the traced tape is the
    tables' own order), m (m + 1) words against matvec's m (m + 8) + 2 -- the cheaper is the
    bound.  Per matrix m (m+1) MPYF, m^2 ADDF, m stores."""
    m = cfg.svf_order
    n = 1 if cfg.svf_method == "zoh" else 2
    mix = Counter()
    for _ in range(n):
        mix += words(mpy=m * (m + 1), add=m * m, store=m)
    return mix, f"SVF m={m}: {n} x words(mpy m(m+1), add m^2, store m)"


_SC_KEEP = _c(STF__STF=1, STI__STI=1)
"""sin phi, cos phi kept for the order products as 40-bit values: STF||STF, STI||STI."""
_SC_BACK = _c(LDF__LDF=1, LDI__LDI=1)
"""... and restored by the orders: LDF||LDF, then LDI||LDI into the same two registers."""


def _chain(cfg: FdiConfig) -> Bound:
    # with the order products the chain's sin/cos of phi is theirs too (kept: _SC_KEEP)
    keep, kept = (_SC_KEEP, " + keep sin/cos") if tracked_orders(cfg) else (Counter(), "")
    if cfg.model == "ct":
        # u_c = a sin + w^2 cos, u_s = a cos - w^2 sin with w = phi' / ws, a = phi'' / ws^2:
        # 7 MPYF, 2 ADDF/SUBF and sin/cos of phi; 4 SVFs (y1, y2, u_c, u_s); 2 RLS (d = 4).
        svf, svf_f = _svf(cfg)
        rls, rls_f = _rls(rm.CT_DIM, cfg)
        mix = words(mpy=7, add=2) + sincos() + svf + svf + svf + svf + rls + rls + keep
        formula = f"words(mpy 7, add 2) + sincos + 4 x [{svf_f}] + 2 x [{rls_f}]{kept}"
    else:
        # f1, f2 = amp (cos, sin) phi, amp = (phi' / w_ref)^2 (unbalance: 2 MPYF) or
        # phi'' / w_ref^2 (literal: 1), stored; the lags are a circular buffer (no copies);
        # 2 RLS (d = 4, or 6 with eq. 45's forcing lags).
        mpy = 4 if cfg.forcing == "unbalance" else 3
        rls, rls_f = _rls(rm.dt_dim(cfg.forcing_lags), cfg)
        mix = words(mpy=mpy, store=2) + sincos() + rls + rls + keep
        formula = f"words(mpy {mpy}, store 2) + sincos + 2 x [{rls_f}]{kept}"
    return Bound("chain", mix, formula)


def _band() -> Bound:
    # Per probe the biquad (dsp.band eq. 3): g x (MPYF, x a memory operand), b = g x + z1
    # (ADDF), a1 b (MPYF), z1' = z2 - a1 b (SUBF), (-a2) b (MPYF), z2' = (-a2) b - g x (SUBF);
    # z1', z2', b stored: 3 MPYF || ADDF/SUBF words, the stores in the others' slots.
    mix = words(mpy=6, add=6, store=6)
    return Bound("band", mix, "2 x words(mpy 3, add 3, store 3)")


def _coefficients() -> Bound:
    # Per probe: A1 = |theta0| (ABSF), r = rsqrt(A1); omega0 = r ws (1 MPYF); xi = theta1 r
    # (-0.5) (2); B = b1^2 + b2^2 (2 MPYF, 1 ADDF); e = sqrt(B) r^2 (2 MPYF, sqrt); stores
    # omega0, xi, e.  Then e = 0.5 (e1 + e2) (1 MPYF, 1 ADDF, 1 store).
    mix = words(mpy=15, add=3, store=7, alu={"ABSF": 2}) + rsqrt() + rsqrt() + sqrt() + sqrt()
    return Bound("coefficients", mix, "words(mpy 15, add 3, store 7, alu ABSF 2) + 2 rsqrt + "
                 "2 sqrt")


def _window(c: int, p: int, r: int, b: int) -> Bound:
    # n += 1 (ADDI, STI), 1/n = recip(FLOAT n) once for all lanes (the same n); per Welford
    # lane d = x - mean, mean += d/n, S += (d (x - mean) - S)/n: 3 MPYF, 5 ADDF/SUBF, 2 RND,
    # 2 STF; per mean-only lane (the P order products) 1 MPYF, 2 ADDF/SUBF, 1 RND, 1 STF; per
    # range lane (R: the residuals) max and min, each CMPF and two LDFcond (the first sample
    # takes x), 2 STF, with the first-sample test (CMPI) once (the order lanes' DC references
    # need it too); per moment lane (B: the band outputs, dsp.window_stats.moment_update) the
    # powers b^2, b^3, b^4 (3 MPYF) and four means as the mean-only lanes'.
    mix = words(mpy=3 * c + p + 7 * b, add=5 * c + 2 * p + 8 * b,
                store=2 * c + p + 2 * r + 4 * b + 1, alu={"ADDI": 1, "FLOAT": 1},
                single={"RND": 2 * c + p + 4 * b, "CMPF": 2 * r, "LDFcond": 4 * r,
                        "CMPI": 1 if r or p else 0}) + recip()
    return Bound("window", mix, f"C={c}, P={p}, R={r}, B={b}: words(mpy 3C+P+7B, add "
                 "5C+2P+8B, store 2C+P+2R+4B+1, alu ADDI FLOAT) + (2C+P+4B) RND + 2R CMPF + "
                 "4R LDFcond + [CMPI] + recip")


def _orders(orders: tuple, residual: bool) -> Bound:
    # sin and cos of phi restored from the chain (_SC_BACK); the DC references o_i = y_i +
    # nudge at the window's first sample (ADDF, LDFcond, store per probe); with ½X sin and cos
    # of the half angle; each harmonic not known by angle addition (4 MPYF, 2 ADDF/SUBF), every
    # harmonic's cos and sin stored (2H); per probe y' = y - o (SUBF), y'^2 with ``residual``
    # (MPYF), the 2K products y' cos, y' sin (MPYF), each stored [dsp.orders.order_lanes].
    h, k, res = len(harmonics(orders)), len(orders), int(residual)
    rot = h - (2 if 0.5 in orders else 1)              # harmonics by angle addition
    mpy, add = 4 * rot + 2 * (res + 2 * k), 2 + 2 * rot + 2
    store = 2 + 2 * h + 2 * (1 + res + 2 * k)
    mix, formula = _SC_BACK, "restore sin/cos"
    if 0.5 in orders:
        mix, formula = mix + sincos(), "restore sin/cos + sin/cos(half)"
    return Bound("orders", words(mpy=mpy, add=add, store=store, single={"LDFcond": 2}) + mix,
                 f"H={h}, K={k}: words(mpy {mpy}, add {add}, store {store}) + 2 LDFcond + "
                 f"{formula}")


def _amplitudes(orders: tuple, p: int, signal: bool) -> Bound:
    # The joint least-squares fit of DC and K orders, D = 2K (dsp.orders.order_fit,
    # dsp.cholesky).  The centred Gram's D(D+1)/2 entries: the harmonic pair's ADDF/SUBF (none
    # for the K cos-sin entries of one order, whose difference harmonic is sin 0), the MPYF by
    # 1/2, the centring MPYF and SUBF.  Cholesky: per pivot the j squares (MPYF, SUBF), the
    # floor (CMPF, 2 LDFcond), rsqrt, store; per L_ij below it the j products (MPYF, SUBF), the
    # MPYF by 1/L_jj, store.  Per probe: the right-hand side (D MPYF, D SUBF), forward and back
    # substitution (D(D-1)/2 MPYF and SUBF, D MPYF by 1/L_jj, D stores each way), with
    # ``signal`` the residual power (D + 1 MPYF, D + 1 SUBF, store).  Per amplitude (D of
    # them) 2 MPYF + ADDF, the floor (CMPF, LDFcond), sqrt, store; then the P lane means
    # cleared.  Signal, per probe: nonsync = sqrt(floor-clamped power) (CMPF, LDFcond, sqrt,
    # store); crest = max(hi - mu, mu - lo) / sigma guarded (2 SUBF, 2 CMPF, 3 LDFcond, recip,
    # 1 MPYF, store); the band (dsp.band eqs. 4-6): band_rms = sqrt(floor-clamped m2) (CMPF,
    # LDFcond, sqrt, store), var (MPYF, SUBF), mu4 (5 MPYF, 2 SUBF, ADDF), kurt = mu4 / var^2
    # guarded (CMPF, 2 LDFcond, recip, 2 MPYF, store).  P counts every lane mean cleared: the
    # order lanes' and, with ``signal``, the band's moment lanes'.
    k = len(orders)
    d, res = 2 * k, int(signal)
    ent, tri, tet = d * (d + 1) // 2, d * (d - 1) // 2, d * (d - 1) * (d - 2) // 6
    mpy = 2 * ent + (tri + tet + tri) + 2 * (d + 2 * tri + 2 * d + res * (d + 1)) + 2 * d
    add = (ent - k) + ent + (tri + tet) + 2 * (d + 2 * tri + res * (d + 1)) + d
    store = (tri + d) + 2 * (2 * d + res) + d + p
    mix = words(mpy=mpy, add=add, store=store, single={"CMPF": 2 * d, "LDFcond": 3 * d})
    for routine in [rsqrt()] * d + [sqrt()] * d:
        mix += routine
    formula = (f"K={k}, D={d}, P={p}: words(mpy {mpy}, add {add}, store {store}) + 2D CMPF + "
               "3D LDFcond + D rsqrt + D sqrt")
    if signal:
        mix += words(mpy=2 + 16, add=4 + 8, store=4 + 4, single={"CMPF": 6 + 4,
                                                                 "LDFcond": 8 + 6})
        mix += sqrt() + sqrt() + recip() + recip() + sqrt() + sqrt() + recip() + recip()
        formula += (" + words(mpy 18, add 12, store 8) + 10 CMPF + 14 LDFcond + 4 sqrt + "
                    "4 recip")
    return Bound("amplitudes", mix, formula)


def _window_finish(c: int) -> Bound:
    # Per lane: var = S N/(N-1) (MPYF), clamped at 0 (CMPF, LDFcond), std = sqrt(var), stores
    # std and the restart mean = S = 0; one STI resets the count.
    mix = words(mpy=c, store=3 * c + 1, single={"CMPF": c, "LDFcond": c})
    mix += Counter({m: n * c for m, n in sqrt().items()})
    return Bound("window_finish", mix, f"C={c}: words(mpy C, store 3C+1) + C CMPF + C LDFcond "
                 "+ C sqrt")


def _sonfin(net: SonfinNetwork, input_asinh: bool = False, tables: Region | None = None,
            scratch: Region | None = None) -> Bound:
    """The recall; ``tables`` / ``scratch``: the external region the SONFIN tables / the
    recall's scratch (x_s, u, q, s, F', y) were placed in, None on chip."""
    n, m, r, o = net.n_inputs, len(net.mf_centre), net.n_rules, net.n_outputs
    t = int(net.term_mask.sum())
    rep = _c(RPTB=1)
    # x_s = (x - offset) scale (asinh of it with the baseline scaling), stored: a loop over
    # the n inputs.
    mix = rep + words(mpy=n, add=n, store=n)
    if input_asinh:
        mix += Counter({k: v * n for k, v in asinh().items()})
    # u = R x_s [docs/reference/c3x.md §8 matrix x vector], when the network has a linear transform.
    if net.lt is not None:
        mix += matvec(n, n)
    # q_k = ((u - c_k) / w_k)^2, stored: a loop over the M membership functions.
    mix += rep + words(mpy=2 * m, add=m, store=m)
    # s_i = sum of the rule's n q's (RPTS of ADDF3 per rule), running min (CMPF, LDFcond),
    # stored: a loop over the R rules -- a DBcondD loop around the RPTS (no nesting, §7.3;
    # its slots: the CMPF, LDFcond and STF), an RPTB when n <= 2 leaves no inner loop.
    inner = n > 2
    mix += (_outer_loop(r) if inner else rep) + Counter({"RPTS": r if inner else 0}) + words(
        add=r * (n - 1), store=r, single={"CMPF": r, "LDFcond": r})
    # F'_i = exp(min(s_min - s_i, cap)) (SUBF, CMPF, LDFcond, exp), sum += F'_i (ADDF), stored.
    mix += rep + words(add=2 * r, store=r, single={"CMPF": r, "LDFcond": r})
    mix += Counter({k: v * r for k, v in exp().items()})
    # 1 / sum F'.
    mix += recip()
    # y_o = (sum_i F'_i (a0_oi + sum of its present terms a x_s)) / sum: per output a repeat
    # loop over the rules (RPTS of MPYF3||ADDF3 when there are no terms and the a0 are on
    # chip, else RPTB: an external a0 is an LDF of its own in the body), the product by 1/sum
    # and the store; the outputs a DBcondD loop around them (no nesting, §7.3; its slots: the
    # last ADDF, the MPYF by 1/sum, the STF).
    mix += _outer_loop(o) + Counter({"RPTS" if t == 0 and tables is None else "RPTB": o})
    mix += words(mpy=o * r + t + o, add=o * r - o + t, store=o)
    # argmax: CMPF, LDFcond, LDIcond per output after the first.
    mix += _c(CMPF=o - 1, LDFcond=o - 1, LDIcond=o - 1)
    lt = " + matvec(n, n)" if net.lt is not None else ""
    lt += " + n asinh" if input_asinh else ""
    formula = (f"n={n} M={m} R={r} O={o} T={t}: {3 + (not inner)} RPTB + words(mpy n, add n, "
               f"store n){lt} + words(mpy 2M, add M, store M) + "
               f"{'DBcondD loop + R RPTS' if inner else ''} + words(add R(n-1), store R) + "
               "words(add 2R, store R) + 2R CMPF + 2R LDFcond + R exp + recip + DBcondD loop "
               "+ O RPTS/RPTB + words(mpy OR+T+O, add OR-O+T, store O) + 3(O-1) argmax")
    if scratch is not None:
        # every store is to the scratch: each its own word, its bus cycles
        mix = _off_chip(mix, scratch)
        formula += f"; stores to {scratch.name}: alone, 2 + {scratch.wait_states} each"
    if tables is not None:
        # Each table word is read once per recall (its one use): offset, scale (n each), R
        # (n x n), c, 1/w (M each), a0 (O x R), the T present terms -- each an LDF of its
        # own (an external operand folds into no arithmetic and pairs with nothing, §7.3),
        # with its bus cycles (§7.4: 1 + w).  The recall's own stored words it reads back
        # (x_s, u, q, F') come from registers: no register allocation, as on chip.
        loads = 2 * n + (n * n if net.lt is not None else 0) + 2 * m + o * r + t
        mix = mix + _c(LDF=loads) + bus_charges(tables, loads, 0)
        formula += (f"; tables in {tables.name}: + (2n{' + n^2' if net.lt is not None else ''}"
                    f" + 2M + OR + T) = {loads} LDF, 1 + {tables.wait_states} each")
    return Bound("sonfin", +mix, formula)


def _decision(*, rails: bool, flat: bool) -> Bound:
    # run = fault ? run + 1 : 0 (CMPI, ADDI, LDIcond), stored; alarm |= run >= latch (CMPI,
    # LDIcond), stored.  The undecided rule (firmware_model.undecided.decision_mix): reason =
    # flag AND needs-angle (AND3, both memory operands), reason != 0 (CMPI), the class word
    # -reason when undecided (NEGI, LDIcond), the run held when undecided (LDIcond), the flag
    # cleared (a store).  With ``rails``, per probe: the bit preset (LDI 0), count > N/2
    # (CMPI, the count a memory operand), LDIcond the bit, OR it in, the count cleared (a
    # store).  With ``flat``, per probe: the preset, std < step (CMPF, memory operand),
    # LDIcond, OR.
    r, f = int(rails), int(flat)
    alu = {"ADDI": 1, "AND": 1, "NEGI": 1, "OR": 2 * (r + f), "LDI": 2 * (r + f)}
    single = {"CMPI": 3 + 2 * r, "LDIcond": 4 + 2 * (r + f), "CMPF": 2 * f}
    mix = words(store=3 + 2 * r, alu=+Counter(alu), single=+Counter(single), pair="STI||STI")
    return Bound("decision", mix, f"words(store {3 + 2 * r}, alu ADDI AND NEGI, "
                 f"{2 * (r + f)} OR, {2 * (r + f)} LDI) + {3 + 2 * r} CMPI + "
                 f"{4 + 2 * (r + f)} LDIcond + {2 * f} CMPF")


def _hostlink(net: SonfinNetwork, wait: int) -> Bound:
    # One store per record word (header, O scores, n features) to the FIFO on IOSTRB: the
    # external bus carries one access per cycle [docs/reference/c3x.md §7.3], each write
    # 2 + w cycles (§7.4): every record word must cross the bus to the FIFO.
    header = record_words(0, 0)
    n = net.n_outputs + net.n_inputs
    return Bound("hostlink", _c(STI=header, STF=n) + _io(0, header + n, wait),
                 f"({header} STI + (O + n) STF) x (2 + {wait}) IOSTRB write")


def _photo_isr() -> Bound:
    # Entry (5); save ST (the LDI sets flags), DP (direct addressing: the interrupted code's
    # page) and AR0 (integer use); DP to the peripherals' page, LDI the timer-1 counter, DP to
    # the latch's page; STI latch; LDI 1, STI flag; restore; RETI.  The firmware's own ISR is
    # already this (the image's INT0 ISR, firmware_model.asmgen.wrapper).
    return Bound("photo_isr", _c(TRAP=1, PUSH=3, LDI=4, STI=2, POP=3, RETI=1),
                 "TRAP + 3 PUSH + 4 LDI + 2 STI + 3 POP + RETI")


def _external(placement: Mapping[str, Region], array: str) -> Region | None:
    """The region ``array`` was placed in if it is external, else None (on chip, or not
    given: the on-chip bound)."""
    region = placement.get(array)
    return region if region is not None and region.kind == "external" else None


def kernel_bounds(cfg: FdiConfig, network: SonfinNetwork | None = None, *,
                  frontend: str = "hardware", input_asinh: bool = False,
                  iostrb_wait: int | None = None,
                  placement: Mapping[str, Region] | None = None) -> dict[str, Bound]:
    """The lower bound of every kernel the firmware runs for ``cfg`` (and ``network``).

    Parameters
    ----------
    cfg : FdiConfig
        The tables' front-end settings (model case, SVF, RLS, speed unit).
    network : SonfinNetwork, optional
        The loaded network; without it there is no sonfin, decision or hostlink kernel.
    frontend : {'hardware', 'ideal'}
        The ideal front end has no ADC read.
    input_asinh : bool
        The network's inputs are asinh-scaled (host.scaling 'baseline'): n asinh in sonfin.
    iostrb_wait : int, optional
        Wait states of IOSTRB, where the ADC and the host-link FIFO sit (default: the card's,
        the default memory map's, firmware_model.memmap.C32_MAP).
    placement : mapping, optional
        Array name -> the Region the linker placed it in (the run's memory image, with the
        configured wait states); an array not given is on chip.  The SONFIN tables and
        scratch in external memory: the recall's table words are LDFs of their own, its
        stores issue alone, with their bus cycles (:func:`_sonfin`); any other kernel whose
        home array (firmware_model.program.HOMES: the array the ledger attributes its
        accesses to) is external: its stores issue alone with their bus cycles, the stack's
        pushes, pops, saves and restores too for the ISRs (:func:`_off_chip`).
    """
    if iostrb_wait is None:
        iostrb_wait = region_of(DEVICE_ADDRESSES["adc_y1"]).wait_states
    placement = dict(placement or {})
    c = n_window_lanes(cfg)                       # the window's lanes
    out = [_isr()] + ([_adc(iostrb_wait)] if frontend == "hardware" else [])
    out += [_acquire(), _keyphasor(cfg), _chain(cfg)] + ([_band()] if cfg.signal else [])
    out += [_rails()] if frontend == "hardware" else []
    out += [_coefficients()] if cfg.model == "ct" else []
    orders = tracked_orders(cfg)
    p = len(lane_names(orders, residual=cfg.signal)) if orders else 0   # mean-only lanes
    r = RANGE_LANES if cfg.signal else 0              # range lanes: the residuals
    b = len(MOMENT_NAMES) // 4 if cfg.signal else 0   # moment lanes: the band outputs
    out += [_orders(orders, cfg.signal)] if p else []
    out += [_window(c, p, r, b), _window_finish(c)]
    out += [_amplitudes(orders, p + len(MOMENT_NAMES) * (b > 0), cfg.signal)] if p else []
    if network is not None:
        out += [_sonfin(network, input_asinh, _external(placement, "sonfin_tables"),
                        _external(placement, "sonfin_scratch")),
                _decision(rails=frontend == "hardware", flat=cfg.signal),
                _hostlink(network, iostrb_wait)]
    out.append(_photo_isr())
    bounds = {b.kernel: b for b in out}
    stack = _external(placement, "stack")
    for k, b in bounds.items():
        home = _external(placement, HOMES.get(k, ""))
        if k in ("sonfin", "adc", "hostlink") or (home is None and stack is None):
            continue
        mix, notes = b.mix, []
        if k == "isr" and home is not None:          # its home is the stack
            mix = _off_chip(mix, home, loads=True)
            notes.append(f"context in {home.name}")
        elif k == "photo_isr":
            stack_ops = Counter({op: mix[op] for op in ("PUSH", "POP")})
            if stack is not None:
                mix = mix + bus_charges(stack, stack_ops["POP"], stack_ops["PUSH"])
                notes.append(f"stack in {stack.name}")
            if home is not None:                   # the latch and flag stores
                mix = _off_chip(mix, home)
                notes.append(f"stores to {home.name}")
        elif home is not None:
            mix = _off_chip(mix, home)
            notes.append(f"stores to {home.name}: alone, 2 + {home.wait_states} each")
        if notes:
            bounds[k] = Bound(k, mix, f"{b.formula}; {', '.join(notes)}")
    return bounds


def table_bounds(tables, *, frontend: str = "hardware", iostrb_wait: int | None = None,
                 placements=None, regions=C32_MAP) -> dict[str, Bound]:
    """:func:`kernel_bounds` of loaded tables (firmware_model.loader.NetworkTables), for the
    run's memory image: ``placements`` (memmap.Placement of each array: RunTrace.placements)
    in ``regions`` (the run's map with its wait states: Target.regions); without
    ``placements`` every array is on chip."""
    by_name = {r.name: r for r in regions}
    placement = {p.name: by_name[p.region] for p in placements or ()}
    return kernel_bounds(tables.config, tables.network, frontend=frontend,
                         input_asinh=tables.scaling.asinh, iostrb_wait=iostrb_wait,
                         placement=placement)
