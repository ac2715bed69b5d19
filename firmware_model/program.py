"""The FDI firmware: boot (load and validate the tables), then the sample ISR.

Boot: :func:`boot` runs the loader's checks (firmware_model.loader); a bad image leaves the
firmware unloaded and the status says why.

Sample ISR (TINT0, once per sample; paper Fig. 1), every step a kernel of dsp/ in the
firmware's number format, for a batch of streams at once:

    context save        ST, R0-R7 (PUSH + PUSHF), AR0-AR7, IR0, IR1, BK, DP, RS, RE, RC
    adc                 LDI of both channels from IOSTRB
    acquire             codes -> micrometres (FLOAT, MPYF); the photo-switch latch -> delta
    keyphasor           phi, phi', phi'' (dsp.keyphasor); "no valid angle" (not valid, or
                        lost) ORed into the window's keyphasor flag
    chain               SVF + regressors + RLS x 2 (dsp.chain: case 1 CT or case 2 DT); with
                        ``orders`` its sin phi, cos phi kept for them (SC_SAVE)
    band                with ``signal``, per probe the 55-95 Hz band-pass biquad (dsp.band),
                        from the first sample on (its start-up transient dies while settling)
    -- from the end of the settling time on: --
    coefficients        omega01, omega02, xi1, xi2, e (dsp.rotor_models.ct_recover) -- CT only
    window              1/n once (and the window's first-sample flag); Welford mean/std of
                        every coefficient (and, with ``signal``, of y1, y2 and the RLS
                        residuals eps1, eps2), the mean of every order lane, the range (max,
                        min) of eps1, eps2, the band outputs' moments mean(b^j), j = 1..4
                        (dsp.window_stats); inside it, before the lanes:
    orders              the probes' DC references (y at the window's first sample), the
                        harmonics of the shaft angle and the DC-free products y' cos(k phi),
                        y' sin(k phi), k = 1, 2 (dsp.orders) -- with ``orders``; k = ½, 1, 2, 3
                        and y'^2 with ``signal``; from the chain's sin/cos (SC_RESTORE)
    rails               per probe, samples whose code is at either ADC rail -- hardware
                        front end
    -- at a window end: --
    window_finish       mean, std -> the 2C window features
    amplitudes          the joint least-squares fit of DC and orders from the lane means
                        (dsp.orders.order_fit): the order amplitudes -- with ``orders``; the
                        non-synchronous RMS (what the fit leaves), the residual's crest
                        factor, the band's RMS and kurtosis -- with ``signal``
                        (dsp.signal_stats, dsp.band)
    sonfin              DI-selected features -> scaling -> SONFIN recall (dsp.sonfin)
    decision            the undecided rule (firmware_model.undecided: no valid angle for
                        features that need it, a clipped or flat probe -> decision
                        UNDECIDED and a reason), then the alarm: latched after
                        ``alarm_latch`` consecutive fault windows, undecided ones skipped
    hostlink            the record to the FIFO (IOSTRB)
    context restore, RETI

Every kernel is inline in the ISR: each has one call site, so the firmware spends no CALL or
RETS on it (docs/firmware.md "Modelled cycles").

The photo-switch ISR (external interrupt) only reads timer 1 and stores the latch and a flag:
its cost is :data:`PHOTO_ISR`.  Case 1 / case 2 and every setting come from the tables.
"""

from __future__ import annotations

import hashlib
import pickle
from collections import Counter
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dsp import rotor_models as rm
from dsp.band import MOMENT_NAMES, band_coeffs, band_design, band_init, band_step
from dsp.chain import CtConfig, DtConfig, ct_init, ct_step, dt_init, dt_step
from dsp.formats import make_arith
from dsp.keyphasor import half_angle, keyphasor_init, keyphasor_step
from dsp.orders import (
    amplitude_names,
    fit_scratch_words,
    lane_names,
    order_fit,
    order_lanes,
    order_offsets,
)
from dsp.signal_stats import SIGNAL_NAMES, signal_window
from dsp.sonfin import quantize_network, sonfin_recall
from dsp.window_stats import (
    mean_update,
    moment_update,
    range_update,
    welford_update,
    window_advance,
    window_finish,
    window_first,
    window_init,
)
from firmware_model.adc import AdcConfig, scale_codes
from firmware_model.errors import TableError
from firmware_model.hostlink import record_words
from firmware_model.loader import NetworkTables, load_tables
from firmware_model.memmap import ArraySpec
from firmware_model.tables import (
    SECTIONS,
    VALUE,
    FdiConfig,
    n_coefficients,
    n_window_lanes,
    tracked_orders,
    words_per_value,
)
from firmware_model.undecided import (
    RAILS_MIX,
    UNDECIDED,
    at_rails,
    decision_mix,
    flat_features,
    flat_threshold_um,
    needs_keyphasor,
    window_reasons,
)

__all__ = ["BootStatus", "WindowOut", "Firmware", "boot", "chain_config", "ct_coefficients",
           "window_signals", "RANGE_LANES",
           "ISR_CONTEXT", "PHOTO_ISR", "SC_SAVE", "SC_RESTORE", "STACK_WORDS", "HOMES", "lanes"]

ISR_CONTEXT = Counter({"TRAP": 1, "PUSH": 24, "PUSHF": 8, "POP": 24, "POPF": 8, "RETI": 1})
"""Interrupt entry (TRAP class, 5), full context save/restore (docs/reference/c3x.md §7.5), RETI."""
PHOTO_ISR = Counter({"TRAP": 1, "PUSH": 3, "LDI": 4, "STI": 2, "POP": 3, "RETI": 1})
"""Photo-switch ISR: save ST, DP, AR0; LDI the peripheral page into DP, LDI timer-1 counter,
LDI the latch's page into DP; STI latch; LDI 1, STI flag; restore; RETI -- the image's INT0
ISR (firmware_model.asmgen.wrapper): direct addressing needs DP, which the interrupted code
owns.  Until 2026-12-25 it was 2 PUSH, 1 LDI, 2 POP: the DP handling the ISS's image showed."""
STACK_WORDS = 34
"""32 context words + the interrupt's PC + the PUSHF/POP scratch word (the kernels are inline:
no return address; an interrupt clears GIE, so the photo-switch ISR never nests in the sample
ISR, docs/reference/c3x.md §7.5; until 2026-12-18 a return-address word was reserved too)."""
HOMES = {"isr": "stack", "acquire": "io", "photo_isr": "io", "keyphasor": "keyphasor",
         "chain": "chain", "band": "band", "coefficients": "coefficients", "window": "window",
         "orders": "orders", "amplitudes": "orders_fit",
         "window_finish": "window", "sonfin": "sonfin_tables", "decision": "alarm",
         "rails": "window"}
"""Kernel -> the array its loads and stores are attributed to (adc, hostlink: IOSTRB)."""
SCRATCH = {"sonfin": "sonfin_scratch"}
"""Kernel -> the array its stores go to where it is not its home (the recall's tables are
read-only; accounting.Ledger's ``scratch``)."""
LITERALS = {"sonfin": "sonfin_constants"}
"""Kernel -> the array of the code's literal constants it reads where they are not in its
home (the recall's routine coefficients are not table words; accounting.Ledger's
``literals``)."""

SC_SAVE = Counter({"STF": 2, "STI": 2})
"""The chain keeps sin phi, cos phi for the order products as 40-bit values: STF (exponent and
high fraction) and STI (the 32-bit fraction) each -- PUSHF/PUSH's split, docs/reference/c3x.md
§7.5 -- so the products see the registers' bits."""
SC_RESTORE = Counter({"LDF": 2, "LDI": 2})
"""The orders restore them: LDF, then LDI into the same register (bits 31-0; 39-32 kept)."""
_TIMING_INT = {"LDI": 3, "ADDI": 1, "SUBI": 1, "STI": 2}   # flag, latch, tick count; clear flag
_FLOAT_OPS = ("FLOAT", "LDF", "MPYF", "STF")
_LOST_FLAG = ("LDI", "XOR", "OR", "OR", "STI")      # flag |= (valid XOR 1) | lost
_DECIDE = Counter({"LDI": 3, "CMPI": 2, "ADDI": 1, "LDIcond": 2, "STI": 2})


@dataclass(frozen=True)
class BootStatus:
    """Result of boot: ``loaded``, and either the tables or the ``reason`` they were refused."""

    loaded: bool
    reason: str | None
    tables: NetworkTables | None


def boot(image: bytes, *, path: str | None = None) -> BootStatus:
    """Load and validate a network-tables image (firmware_model.loader checks).

    The image's ``n_features`` must be the count this firmware's pipeline gives for the
    image's model case (10 for CT, 16 for DT, 24 for DT with the forcing lags), or the
    selection could index past it.

    Parameters
    ----------
    image : bytes
        The whole image.
    path : str, optional
        The file it came from, named in the reason.
    """
    try:
        return BootStatus(True, None, load_tables(image, pipeline=True))
    except TableError as exc:
        return BootStatus(False, str(exc.with_path(path) if path else exc), None)


def chain_config(fdi: FdiConfig) -> CtConfig | DtConfig:
    """The dsp.chain settings of the tables' model case (trace_max 0 = no bound)."""
    bound = fdi.trace_max or None
    if fdi.model == "ct":
        return CtConfig(fs=fdi.fs, cutoff=fdi.svf_cutoff, order=fdi.svf_order,
                        method=fdi.svf_method, lam=fdi.lam, p0=fdi.p0, trace_max=bound,
                        speed_unit=fdi.speed_unit, rls_form=fdi.rls_form)
    return DtConfig(fs=fdi.fs, forcing=fdi.forcing, forcing_lags=fdi.forcing_lags,
                    omega_ref=fdi.omega_ref, lam=fdi.lam,
                    p0=fdi.p0, trace_max=bound, speed_unit=fdi.speed_unit,
                    rls_form=fdi.rls_form)


def ct_coefficients(thetas: list, *, omega_s: float, ar) -> list:
    """The five CT coefficient words omega01, omega02, xi1, xi2, e from both probes' theta words
    (eqs. 36-38 corrected); e is the mean of the two probes' estimates.  Elementwise, so the
    host runs it over whole theta histories."""
    p1, p2 = (rm.ct_recover(thetas[i], probe=i + 1, omega_s=omega_s, ar=ar) for i in (0, 1))
    e = ar.store(ar.mul(ar.const(0.5), ar.add(ar.load(p1["e"]), ar.load(p2["e"]))))
    return [p1["omega0"], p2["omega0"], p1["xi"], p2["xi"], e]


RANGE_LANES = 2
"""Range (max, min) lanes of the window with ``signal``: the residuals eps1, eps2."""


def window_signals(prod_means, means, stds, hi, lo, moments, *, ar, orders: tuple,
                   signal: bool) -> list:
    """The window-end features: the order amplitudes of the joint least-squares fit of the
    order lanes' means (dsp.orders.order_fit), then with ``signal`` the non-synchronous RMS
    (the fit's residual), the residual's crest factor and the band's RMS and kurtosis
    (dsp.signal_stats) from the signal lanes' words -- ``means``, ``stds``: y1, y2, eps1,
    eps2; ``hi``, ``lo``: the range of eps1, eps2; ``moments``: the band's moment lanes
    (dsp.band.MOMENT_NAMES)."""
    amps, powers = order_fit(list(prod_means), ar=ar, orders=orders, residual=signal)
    if not signal:
        return amps
    return amps + signal_window(powers, [means[2], means[3]], [stds[2], stds[3]],
                                [hi[0], hi[1]], [lo[0], lo[1]], list(moments), ar=ar)


@dataclass(frozen=True)
class WindowOut:
    """One window end over the batch: features (B, 2C), scores (B, O), decision (B,;
    UNDECIDED where the window's inputs cannot carry a diagnosis), the alarm, whether some
    sample of the window had no valid shaft angle (B,) and the reason words (B,; 0: decided,
    firmware_model.undecided)."""

    index: int
    features: np.ndarray
    scores: np.ndarray | None
    decision: np.ndarray | None
    alarm: np.ndarray
    keyphasor_lost: np.ndarray
    reason: np.ndarray | None = None


class Firmware:
    """The firmware's state and ISR for ``batch`` streams in number format ``fmt``.

    Parameters
    ----------
    fdi : FdiConfig
        Front end and decision settings (from the tables).
    fmt : str
        Number format ('c3x', 'ieee32', 'float64', 'qM.N').
    batch : int
        Streams replayed at once.
    settle : int
        Samples before the first window (keyphasor and RLS convergence).
    tables : NetworkTables, optional
        The loaded network; without it the ISR stops at the window features.
    adc : AdcConfig, optional
        The analog input; None feeds micrometres straight in (ideal front end).
    tick_s : float, optional
        Timer tick (s) for hardware pulse latches; None takes exact deltas.
    """

    def __init__(self, fdi: FdiConfig, *, fmt: str, batch: int, settle: int,
                 tables: NetworkTables | None = None, adc: AdcConfig | None = None,
                 tick_s: float | None = None) -> None:
        self.ar = ar = make_arith(fmt)
        self.fdi, self.fmt, self.batch, self.settle = fdi, fmt, batch, settle
        self.adc, self.tick_s, self.tables = adc, tick_s, tables
        self.cfg = chain_config(fdi)
        shape = (batch,)
        self.kp = keyphasor_init(ar=ar, batch=shape)
        self.kp_parity = ar.encode(np.zeros(shape))          # the ½X angle's revolution parity
        init = ct_init if fdi.model == "ct" else dt_init
        self.chain = init(self.cfg, ar=ar, batch=shape)
        self.n_model = n_coefficients(fdi)                  # the model's coefficients
        self.n_coef = n_window_lanes(fdi)          # ... and y1, y2, eps1, eps2 with ``signal``
        self.win = window_init(n_window=fdi.window, ar=ar, batch=(self.n_coef, batch))
        self.orders = tracked_orders(fdi)
        self.n_prod = len(lane_names(self.orders, residual=fdi.signal)) if fdi.orders else 0
        self.n_range = RANGE_LANES if fdi.signal else 0
        self.eps_hi = self.eps_lo = ar.encode(np.zeros((self.n_range, batch)))
        # the band lane (dsp.band): coefficients from the tables' fs, per probe its biquad's
        # state and output words, the window's moment lanes of both outputs
        self.band_co = band_coeffs(band_design(fdi.fs), ar=ar) if fdi.signal else None
        self.band = [band_init(ar=ar, batch=shape) for _ in range(2 if fdi.signal else 0)]
        self.band_out: list = []
        self.n_moment = len(MOMENT_NAMES) if fdi.signal else 0
        self.moment_mean = self.moments_from(ar.encode(np.zeros((self.n_moment, batch))))
        self.prod_mean = ar.encode(np.zeros((self.n_prod, batch)))   # order lanes' means
        self.offsets = ar.encode(np.zeros((2 if self.n_prod else 0, batch)))  # DC references
        self.net = None if tables is None else quantize_network(
            ar, tables.network, offset=tables.scaling.offset, scale=tables.scaling.scale,
            asinh=tables.scaling.asinh)
        labels = () if tables is None else tables.network.labels
        self.normal = labels.index("normal") if "normal" in labels else 0
        self.run_len, self.alarm = np.zeros(batch, dtype=np.int64), np.zeros(batch, dtype=bool)
        self.lost = np.zeros(batch, dtype=bool)          # the last sample's dropout state
        self.no_angle = np.zeros(batch, dtype=bool)      # ... no valid angle (~valid | lost)
        # the open window's marks: samples without a valid angle, then (hardware front end)
        # samples of y1, y2 at an ADC rail
        self.win_marks = np.zeros((1 + 2 * (adc is not None), batch), dtype=np.int64)
        self.needs_angle = tables is not None and needs_keyphasor(fdi, tables.selection.indices)
        self.flat = float(ar.decode(ar.encode(flat_threshold_um(adc))))   # the table constant
        self.events: Counter[str] = Counter()
        self.k, self.windows, self.ledger, self._cycles = 0, 0, None, 0
        self.probe = None    # host range analysis: called (kernel, result) after each kernel

    # ---- memory -------------------------------------------------------------------------
    @cached_property
    def net_digest(self) -> str | None:
        """SHA-256 of the quantized network (None without tables): the key of what is derived
        from it once per process -- its literal count, its window-end tape, its schedules."""
        return None if self.net is None else \
            hashlib.sha256(pickle.dumps(self.net, protocol=5)).hexdigest()

    def arrays(self) -> list[ArraySpec]:
        """Every array the firmware keeps, sized in target words (one stream's worth)."""
        v, c, once = words_per_value(self.fmt), self.n_coef, 1.0 / self.fdi.window
        m = self.n_model
        ct = self.fdi.model == "ct"
        out = [ArraySpec("stack", STACK_WORDS, 1.0), ArraySpec("io", 5 + 3 * v, 1.0),
               ArraySpec("keyphasor", (11 if self.fdi.signal else 9) * v, 1.0),
               ArraySpec("chain", _chain_values(self.chain) * v, 1.0),
               ArraySpec("coefficients", (m if ct else 0) * v, 1.0),
               ArraySpec("window", 4 * c * v + 2 + 2 * (self.adc is not None), 1.0),
               ArraySpec("alarm", 3, once)]       # window: + count, flag, the rail counts
        if self.band:     # per probe z1, z2, the output b; g, a1, -a2; the moment lanes' means
            out.append(ArraySpec("band", (3 * len(self.band) + 3 + self.n_moment) * v, 1.0))
        if self.n_prod:      # lanes, their means, DC references, range lanes, the features
            ends = len(amplitude_names(self.orders)) + (len(SIGNAL_NAMES) if self.fdi.signal
                                                        else 0)
            out.append(ArraySpec("orders", (2 * self.n_prod + 2 + 2 * self.n_range + ends) * v,
                                 1.0))
            out.append(ArraySpec("orders_fit", fit_scratch_words(self.orders,
                                                                 residual=self.fdi.signal) * v,
                                 once))
        if self.tables is not None:
            tables, scratch = _sonfin_words(self.tables, self.fmt)
            out += [ArraySpec("sonfin_tables", tables, once),
                    ArraySpec("sonfin_scratch", scratch, once),
                    ArraySpec("sonfin_constants", self._recall_constants() * v, once)]
        return out

    def _recall_constants(self) -> int:
        """The ``sonfin_constants`` array's words: the distinct literal constants one recall
        reads -- the coefficients of exp, recip (and asinh with the baseline scaling), the
        firing cap -- counted once per process for each network and format (a c3x recall
        takes 0.1 s: :func:`_literals`).  (float64 runs its routines in numpy as pseudo-ops,
        priced alone as the c3x routines' mixes outside the modelled schedule: only the cap is
        its.)"""
        key = (self.fmt, self.net_digest)
        if key not in _RECALL_CONSTANTS:
            _RECALL_CONSTANTS[key] = _literals(self.fmt, self.net)
        return _RECALL_CONSTANTS[key]

    def attach(self, ledger) -> None:
        """Give the firmware the Ledger that prices its kernels (after linking); the modelled
        schedules go into it next (firmware_model.modelled.model_schedules)."""
        self.ledger = ledger

    # ---- the ISRs ----------------------------------------------------------------------
    def photo_isr_cycles(self) -> int:
        """Cycles of one photo-switch ISR (recorded in the ledger as 'photo_isr')."""
        return self.ledger.price("photo_isr", PHOTO_ISR)

    def sample(self, y1, y2, pulse, timing) -> tuple[int, WindowOut | None]:
        """One sample ISR over the batch; returns (cycles, window output or None).

        ``y1``, ``y2``: ADC codes (int) or micrometres (ideal); ``pulse``: bool per stream;
        ``timing``: timer ticks from the latch (int) or exact delta (s).
        """
        self._cycles = 0
        self._charge("isr", ISR_CONTEXT)
        x = self._acquire(y1, y2, timing)
        x.update(self._kernel("keyphasor", self._keyphasor, pulse, x.pop("delta")))
        self._kernel("chain", self.chain_step, self.chain, x, ar=self.ar)
        if self.band:
            self.band, self.band_out = self._kernel("band", self.band_words, self.band, x,
                                                    ar=self.ar)
        out = None
        if self.k >= self.settle:
            self.win_marks += self.window_marks(self.no_angle, y1, y2)
            if self.adc is not None:
                self._charge("rails", RAILS_MIX)
            signal = [x["y1"], x["y2"], *self.chain["eps"]] if self.fdi.signal else []
            coef = self._coefficients() + signal
            self._window_step(np.stack(coef), x, signal[2:])
            if self.win.n == self.win.n_window:
                out = self._window_end()
        self.k += 1
        return self._cycles, out

    # ---- ISR steps ----------------------------------------------------------------------
    def _acquire(self, y1, y2, timing) -> dict:
        if self.adc is not None:
            self._charge("adc", {"LDI": 2})
        return self._kernel("acquire", self._acquire_words, y1, y2, timing)

    def acquire_counts(self) -> Counter:
        """The acquire kernel's mix per sample (:meth:`_acquire_words` on one sample)."""
        ar, saved = self.ar, Counter(self.ar.counts)
        ar.reset_counts()
        codes = np.zeros(self.batch, np.int64 if self.adc is not None else np.float64)
        self._acquire_words(codes, codes, np.zeros(self.batch, np.int64 if self.tick_s is not
                                                   None else np.float64))
        counts = Counter(ar.counts)
        ar.reset_counts()
        ar.counts.update(saved)
        return counts

    def _acquire_words(self, y1, y2, timing) -> dict:
        ar = self.ar
        for m, n in _TIMING_INT.items():
            ar.count(m, n)
        if self.adc is not None:
            words = {"y1": scale_codes(y1, self.adc, ar=ar), "y2": scale_codes(y2, self.adc, ar=ar)}
        else:
            words = {"y1": ar.encode(y1), "y2": ar.encode(y2)}
            for m in _FLOAT_OPS:
                ar.count(m, 2)
        if self.tick_s is not None:
            words["delta"] = ar.store(ar.mul(ar.float_(timing), ar.const(self.tick_s)))
        else:
            words["delta"] = ar.encode(timing)
            for m in _FLOAT_OPS:
                ar.count(m)
        return words

    def _keyphasor(self, pulse, delta) -> dict:
        since = self.kp.since
        self.kp, phi, dphi, ddphi, valid, lost = keyphasor_step(self.kp, pulse, delta,
                                                                fs=self.fdi.fs, ar=self.ar)
        half = None
        if self.fdi.signal:
            self.kp_parity, half = half_angle(self.kp_parity, since, self.kp.since, phi,
                                              ar=self.ar)
        self.note_lost(lost, valid)
        return self.keyphasor_words(phi, dphi, ddphi, half)

    def keyphasor_words(self, phi, dphi, ddphi, half=None, *, ar=None) -> dict:
        """The keyphasor's registers -> the words the chain reads (speed in speed_unit) and,
        with ``signal``, the ½X angle the orders read; the no-valid-angle condition (not
        valid, or lost) ORed into the window's flag word (LDI, XOR, OR, OR, STI).  ``ar``: the
        arithmetic (default the firmware's; a traced one in the compiled ISR)."""
        ar, su = self.ar if ar is None else ar, self.fdi.speed_unit
        for m in _LOST_FLAG:
            ar.count(m)
        if su != 1.0:
            dphi, ddphi = ar.mul(dphi, ar.const(1.0 / su)), ar.mul(ddphi, ar.const(1.0 / su ** 2))
        words = {"phi": ar.store(phi), "dphi": ar.store(dphi), "ddphi": ar.store(ddphi)}
        if half is not None:
            words["half"] = ar.store(half)
        return words

    def chain_step(self, st: dict, x: dict, *, ar) -> dict:
        """The chain's step (dsp.chain, the tables' model case) on state ``st``; with the order
        products it keeps sin phi, cos phi for them (:data:`SC_SAVE`)."""
        st = (ct_step if self.fdi.model == "ct" else dt_step)(st, x, ar=ar)
        if self.n_prod:
            for m, n in SC_SAVE.items():
                ar.count(m, n)
        return st

    def band_words(self, band: list, x: dict, *, ar) -> tuple[list, list]:
        """The band lane's step (dsp.band.band_step) of both probes' words in ``x``: (their
        biquad states, their output words)."""
        steps = [band_step(st, x[key], self.band_co, ar=ar)
                 for st, key in zip(band, ("y1", "y2"))]
        return [st for st, _ in steps], [b for _, b in steps]

    def order_words(self, x: dict, sc, offsets, first, *, ar) -> tuple:
        """(DC references, order lanes) of the sample's words ``x`` (dsp.orders): the
        references ``offsets`` updated at the window's ``first`` sample, then the lane words
        from the chain's sin phi, cos phi ``sc``, restored as 40-bit registers
        (:data:`SC_RESTORE`)."""
        for m, n in SC_RESTORE.items():
            ar.count(m, n)
        offsets = order_offsets(list(offsets), x["y1"], x["y2"], first, ar=ar)
        return offsets, order_lanes(x["y1"], x["y2"], offsets, x["phi"], ar=ar,
                                    orders=self.orders, residual=self.fdi.signal,
                                    half=x.get("half"), sc=sc)

    def note_lost(self, lost, valid) -> np.ndarray:
        """The keyphasor's flags of one sample (B,) or of consecutive samples (K, B): count the
        samples in the lost state (a dropout: no pulse for 1.5 periods after it was valid),
        the dropouts (entries into it) and the samples before it was ever valid (fewer than
        three pulses); returns each sample's "no valid shaft angle" flag, ~valid | lost (the
        window's keyphasor flag ORs it)."""
        lost = np.asarray(lost, dtype=bool).reshape(-1, self.batch)
        valid = np.asarray(valid, dtype=bool).reshape(-1, self.batch)
        before = np.concatenate([self.lost[None], lost[:-1]])
        self.events["keyphasor_lost_samples"] += int(np.count_nonzero(lost))
        self.events["keyphasor_dropouts"] += int(np.count_nonzero(lost & ~before))
        self.events["keyphasor_invalid_samples"] += int(np.count_nonzero(~valid))
        self.lost = lost[-1].copy()
        no_angle = ~valid | lost
        self.no_angle = no_angle[-1].copy()
        return no_angle

    def window_marks(self, no_angle, y1, y2) -> np.ndarray:
        """What a sample (B,) or samples (K, B) add to the window's marks: (M, B) or (K, M, B),
        the no-angle flag, then with the ADC the rail hits of the codes y1, y2."""
        marks = [np.asarray(no_angle, dtype=np.int64)]
        if self.adc is not None:
            marks += [at_rails(y, self.adc).astype(np.int64) for y in (y1, y2)]
        return np.stack(marks, axis=-2)

    def _coefficients(self) -> list:
        thetas = [r.theta for r in self.chain["rls"]]
        if self.fdi.model == "dt":
            return [w for t in thetas for w in t]
        return self._kernel("coefficients", ct_coefficients, thetas, omega_s=self.cfg.cutoff,
                            ar=self.ar)

    def _window_step(self, coef, x, eps) -> None:
        """The window's step: the count, 1/n and the first-sample flag once, the order lanes
        (the 'orders' kernel, which needs the flag), Welford per coefficient lane, the mean
        per order lane, max/min per range lane -- one 'window' charge."""
        ar, win = self.ar, self.win
        ar.reset_counts()
        first = window_first(win.n + 1, ar=ar) if self.n_range or self.n_prod else None
        mix = Counter(ar.counts)
        prods = []
        if self.n_prod:
            self.offsets, prods = self._kernel("orders", self.order_words, x, self.chain["sc"],
                                               self.offsets, first, ar=ar)
            self.offsets = np.stack(self.offsets)
        ar.reset_counts()
        inv = window_advance(win, ar=ar)
        mix += ar.counts
        ar.reset_counts()
        win.mean, win.s = welford_update(win.mean, win.s, coef, inv, ar=ar)
        mix += lanes(ar.counts, self.n_coef)
        if self.n_prod:
            ar.reset_counts()
            self.prod_mean = mean_update(self.prod_mean, np.stack(prods), inv, ar=ar)
            mix += lanes(ar.counts, self.n_prod)
        if self.n_range:
            ar.reset_counts()
            self.eps_hi, self.eps_lo = range_update(self.eps_hi, self.eps_lo, np.stack(eps),
                                                    first, ar=ar)
            mix += lanes(ar.counts, self.n_range)
        if self.n_moment:         # both probes' moment lanes at once: words (probe, B)
            ar.reset_counts()
            self.moment_mean = moment_update(self.moment_mean, np.stack(self.band_out), inv,
                                             ar=ar)
            mix += lanes(ar.counts, len(self.band_out))
        if self.probe is not None:
            self.probe("window", None)
        self._charge("window", mix)

    def _window_end(self) -> WindowOut:
        out = self.window_out(*self.finish_windows(self.win, self.prod_mean, self.eps_hi,
                                                   self.eps_lo, self.moment_rows()))
        self.prod_mean = self.ar.encode(np.zeros((self.n_prod, self.batch)))
        self.moment_mean = self.moments_from(self.ar.encode(np.zeros((self.n_moment,
                                                                      self.batch))))
        return out

    def moment_rows(self) -> list:
        """The moment lanes' words in dsp.band.MOMENT_NAMES' order (probe-major): row 4 i + j
        is mean(b_i^(j+1)) -- ``moment_mean`` holds them power-major, one word (probe, B) per
        power, as dsp.window_stats.moment_update stores both probes' lanes at once."""
        return [m[i] for i in range(len(self.band)) for m in self.moment_mean]

    def moments_from(self, rows) -> list:
        """``moment_mean`` (power-major words (probe, B)) from rows in :meth:`moment_rows`'
        order."""
        rows = np.asarray(rows)
        return [rows[j::4] for j in range(4)] if len(rows) else []

    def finish_windows(self, win, prod_means, hi=None, lo=None, moments=None, *,
                       calls: int = 1) -> tuple:
        """window_finish, the window-end features, the DI-selected features, SONFIN recall and
        the host-link record for ``calls`` window ends at once (the words of ``win``,
        ``prod_means``, the range lanes ``hi``, ``lo`` and the band's moment lanes
        ``moments`` carry a windows axis after the lane axis when ``calls`` > 1: one
        vectorized pass, each window charged).

        Returns (features (*windows, B, F), scores (*windows, B, O) or None, decisions or None).
        """
        ar = self.ar
        means, stds = self._kernel("window_finish", window_finish, win, ar=ar,
                                   scale=self.n_coef, calls=calls)
        words = [w for c in range(self.n_coef) for w in (means[c], stds[c])]
        if self.n_prod:
            words += self._kernel("amplitudes", self._amplitudes, prod_means,
                                  means[self.n_model:], stds[self.n_model:], hi, lo, moments,
                                  calls=calls)
        feats = np.stack([np.asarray(ar.decode(w), dtype=np.float64) for w in words], axis=-1)
        if self.net is None:
            return feats, None, None
        sel = [words[i] for i in self.tables.selection.indices]
        res = self._kernel("sonfin", sonfin_recall, ar, self.net, sel, calls=calls)
        scores = np.stack([np.asarray(ar.decode(w), dtype=np.float64) for w in res.scores], -1)
        decision = np.broadcast_to(np.asarray(res.decision, dtype=np.int64), feats.shape[:-1])
        header = record_words(0, 0)
        self._charge("hostlink", {"STI": header, "STF": len(res.scores) + len(sel)},
                     calls=calls)
        return feats, scores, decision

    def _amplitudes(self, prod_means, means, stds, hi, lo, moments, *, ar=None) -> list:
        """The window-end features (:func:`window_signals`), and the product and moment means
        cleared for the next window (the range lanes restart at their first sample); ``ar``:
        the arithmetic (default the firmware's; a traced one for the modelled schedule)."""
        ar = self.ar if ar is None else ar
        amps = window_signals(prod_means, means, stds, hi, lo, moments, ar=ar,
                              orders=self.orders, signal=self.fdi.signal)
        zero = ar.const(0.0)
        for _ in range(self.n_prod + self.n_moment):
            ar.store(zero)
        return amps

    def window_out(self, feats, scores, decision, marks=None) -> WindowOut:
        """The undecided rule and the alarm update of one window end, and its output;
        ``marks``: the window's marks (:meth:`window_marks` summed; default: the open
        window's, which restart clear)."""
        if marks is None:
            marks, self.win_marks = self.win_marks, np.zeros_like(self.win_marks)
        return self.window_outs(feats[None], None if scores is None else scores[None],
                                None if decision is None else decision[None], marks[None])[0]

    def window_outs(self, feats, scores, decision, marks) -> list[WindowOut]:
        """:meth:`window_out` of W consecutive window ends at once -- features (W, B, F),
        scores (W, B, O) or None, decisions (W, B) or None, marks (W, M, B) -- the decision
        kernel charged as W calls (one call's cycles added to the period's)."""
        lost = marks[:, 0] > 0
        reason = alarms = None
        if decision is not None:
            flat = flat_features(self.fdi)
            reason = window_reasons(
                no_angle=lost, needs_angle=self.needs_angle,
                rails=np.moveaxis(marks[:, 1:], 1, 0) if self.adc is not None else None,
                window=self.fdi.window,
                y_std=None if flat is None else np.moveaxis(feats[..., list(flat)], -1, 0),
                flat=self.flat)
            decision = np.where(reason != 0, UNDECIDED, decision)
            alarms = [self._decide(d) for d in decision]
            self._charge("decision", self.decision_counts(), calls=len(decision))
        outs = []
        for w in range(len(feats)):
            outs.append(WindowOut(self.windows, feats[w], None if scores is None else scores[w],
                                  None if decision is None else decision[w],
                                  self.alarm.copy() if alarms is None else alarms[w], lost[w],
                                  None if reason is None else reason[w]))
            self.windows += 1
        return outs

    def decision_counts(self) -> Counter:
        """The decision kernel's mix per window end: the alarm update and the undecided rule
        (undecided.decision_mix)."""
        return _DECIDE + decision_mix(rails=self.adc is not None, flat=self.fdi.signal)

    def _decide(self, decision: np.ndarray) -> np.ndarray:
        """Consecutive fault windows per stream; the alarm latches at ``alarm_latch``.  An
        undecided window is skipped: the run neither grows nor restarts.  Returns the alarm
        after this window (the undecided rule's instructions, undecided.decision_mix, are
        charged by :meth:`window_outs`)."""
        fault = decision != self.normal
        held = decision == UNDECIDED
        self.run_len = np.where(held, self.run_len, np.where(fault, self.run_len + 1, 0))
        self.alarm |= self.run_len >= self.fdi.alarm_latch
        return self.alarm.copy()

    # ---- accounting ---------------------------------------------------------------------
    def _kernel(self, name, fn, *args, scale: int = 1, calls: int = 1, **kw):
        """Run ``fn`` and charge its counts delta (times ``scale`` parallel lanes) to ``name``,
        as ``calls`` calls (a vectorized pass over that many samples or windows)."""
        self.ar.reset_counts()
        result = fn(*args, **kw)
        if self.probe is not None:
            self.probe(name, result)
        self._charge(name, lanes(self.ar.counts, scale), calls=calls)
        return result

    def _charge(self, name, counts, *, calls: int = 1) -> int:
        """Charge ``calls`` calls of mix ``counts``; adds one call's cycles to the period's."""
        cycles = self.ledger.charge(name, counts, calls=calls)
        self._cycles += cycles
        return cycles


def lanes(counts, scale: int) -> Counter:
    """A one-lane instruction mix times ``scale`` parallel lanes (the window's coefficients)."""
    return Counter(counts) if scale == 1 else Counter({m: n * scale for m, n in counts.items()})


def _chain_values(chain: dict) -> int:
    """Value words of the chain's state and tables (SVF tables and states, lags, theta, P or
    its UD factors, the RLS scratch: h (d words), or f and k (2d - 1) for the UD form)."""
    n = sum(len(r.theta) * (2 if r.form == "conventional" else 3) - (r.form == "ud") + len(r.p)
            for r in chain["rls"])
    if "svf" in chain:
        co = chain["coeffs"]
        tabs = [co.a, co.b] + [t for t in (co.c, co.d) if t is not None]
        n += sum(np.size(np.asarray(t, dtype=object)) for t in tabs)
        n += sum(len(s) for s in chain["svf"].values())
    else:
        n += len(chain["lags"]) + 2                                    # lags, f1(k), f2(k)
    return n


def _sonfin_words(tables: NetworkTables, fmt: str) -> tuple[int, int]:
    """(tables, scratch) words of the recall in format ``fmt``.

    Tables: the image's sections the recall reads (tables.words_used(); mf_width and the
    strings stay on the host, and the per-variable Q formats become the immediate shift counts
    of the fixed-point build's ASH instructions, no data words), value sections re-sized to
    ``fmt``'s words per value.
    Scratch (dsp.sonfin schedule): x_s, u (with lt), q, s, F' and the scores.
    """
    host_only = ("mf_width", "feature_names", "labels", "var_names", "var_formats")
    ratio = words_per_value(fmt) / words_per_value(tables.number_format)
    kinds = {s.name: s.kind for s in SECTIONS}
    words = sum(int(n * ratio) if kinds[name] == VALUE else n
                for name, n in tables.words_used().items() if name not in host_only)
    net = tables.network
    n, m, r, o = net.n_inputs, len(net.mf_centre), net.n_rules, net.n_outputs
    scratch = n + (n if net.lt is not None else 0) + m + 2 * r + o
    return words, scratch * words_per_value(fmt)


_RECALL_CONSTANTS: dict = {}   # (format, digest of the quantized network) -> its literals


def _literals(fmt: str, net) -> int:
    """The distinct words of the literal constants (``ar.const``) one recall of ``net`` reads
    in format ``fmt`` (Firmware._recall_constants), counted by running it with ``const``
    recorded."""
    ar = make_arith(fmt)
    seen, const = set(), ar.const

    def recorded(x):
        seen.add(np.asarray(ar.encode(float(x))).tobytes())     # one word per distinct word
        return const(x)

    ar.const = recorded
    sonfin_recall(ar, net, [ar.encode(0.5)] * net.n_inputs)
    return len(seen)
