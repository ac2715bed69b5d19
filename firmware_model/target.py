"""The TMS320C32 target: clock grade, memory map, timers, ADC, host link and the firmware.

``Target(TargetConfig(...))`` wires the pieces; :meth:`Target.boot` loads a tables image;
:meth:`Target.run` replays recordings (any objects with ``t0``, ``fs``, ``y1``, ``y2`` (um)
and ``keyphasor`` pulse times, e.g. host.recording.Recording) through the firmware and returns
a :class:`RunTrace`.  Recordings of equal length replay at once as a batch of streams; cycles
are per stream (every stream runs the same instructions).  Records stream out through the
``on_record`` callback as each window ends, so an interrupted run keeps what it produced.

Timing per sample period (budget = 2 * timer-0 period cycles, docs/reference/c3x.md §7.6): the
sample ISR plus the photo-switch ISR when a pulse fell in the period (on any stream:
pessimistic).  A period whose ISRs exceed the budget is an overrun (the next TINT0 arrives
before RETI).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from firmware_model.accounting import KernelStats, Ledger
from firmware_model.adc import AdcConfig, adc_codes, card_for
from firmware_model.compiled_isr import CompiledIsr, compiled_formats
from firmware_model.engines import ENGINES
from firmware_model.hostlink import DiagnosisRecord, HostLink
from firmware_model.loader import NetworkTables
from firmware_model.memmap import DEVICE_ADDRESSES, MemoryImage, c32_map, link, region_of
from firmware_model.modelled import model_schedules
from firmware_model.per_variable import per_variable
from firmware_model.program import HOMES, LITERALS, SCRATCH, BootStatus, Firmware, boot
from firmware_model.tables import FdiConfig, fixed_words
from firmware_model.timer import TimerSetup, capture_pulses, timer0_setup
from firmware_model.undecided import UNDECIDED, UNDECIDED_LABEL, reason_text

__all__ = ["TargetConfig", "IsrStats", "RunTrace", "Target", "FirmwareNotLoaded", "run",
           "ENGINES", "BLOCK_SAMPLES", "TargetRun", "window_features"]

FRONTENDS = ("hardware", "ideal")
BLOCK_SAMPLES = 60_000
"""Periods per compiled block (5 min at 200 Hz; ~60 word arrays of that length per stream)."""


class FirmwareNotLoaded(RuntimeError):
    """run() without loaded tables and without a front-end configuration."""


@dataclass(frozen=True)
class TargetConfig:
    """The card: clock grade, external wait states, sample rate, number format, front end.

    ``rate`` None takes the tables' design rate; ``fmt`` None the tables' number format.
    ``frontend='ideal'`` feeds exact micrometres and pulse times (no ADC, no timer latch).
    ``placement`` is the linker policy ('onchip', 'hot', 'external'), ``pin`` explicit
    placements {array: region}.  ``settle_s``: seconds before the first decision window.
    ``engine``: 'counting' steps the ISR sample by sample through the counting arithmetic;
    'interp' and 'codegen' run it on compiled tapes (firmware_model.compiled_isr: the same
    words and cycles; c3x, float64, ieee32) executed by the tape interpreter or by generated
    machine code (its first compile takes tens of seconds, then it is cached on disk); 'auto'
    takes the counting path for the fixed-point formats and otherwise the tapes, as machine
    code when it is cached or the run is long (dsp.trace.interp.AUTO_CODEGEN_SAMPLES).
    'iss' (c3x only) runs the same tapes as C3x programs on the instruction-set simulator
    (firmware_model.iss_engine): the same words, and the ISS's cycle counts beside the
    modelled ones (RunTrace.iss, RunTrace.iss_kernels).
    """

    clock: int = 60
    wait_states: int = 0
    iostrb_wait_states: int = 1
    rate: float | None = None
    fmt: str | None = None
    latency_cycles: int = 14
    frontend: str = "hardware"
    adc: AdcConfig = field(default_factory=AdcConfig)
    placement: str = "onchip"
    pin: Mapping[str, str] = field(default_factory=dict)
    settle_s: float = 2.0
    sram_words: int = 32768
    fifo_depth: int = 16
    engine: str = "auto"

    def __post_init__(self) -> None:
        if self.frontend not in FRONTENDS:
            raise ValueError(f"frontend {self.frontend!r}; expected one of {FRONTENDS}")
        if self.engine not in ENGINES:
            raise ValueError(f"engine {self.engine!r}; expected one of {ENGINES}")
        if not (np.isfinite(self.settle_s) and self.settle_s >= 0):
            raise ValueError(f"settle_s must be >= 0, got {self.settle_s!r}")


@dataclass(frozen=True)
class IsrStats:
    """Sample-period cycles: min/mean/max, budget, overruns and CPU load (%)."""

    periods: int
    min: int
    mean: float
    max: int
    budget: int
    overruns: int
    load_percent: float
    worst_percent: float


@dataclass(frozen=True)
class IssSplit:
    """The ISS's counts with the window end deferred to a background loop: the sample ISR
    without it (``isr``), the window end's cycles (``background_max``, ``background_mean``
    over ``windows``), and a floor on the cycles the background has in one window:
    ``window_periods`` x (budget - the ISR's worst)."""

    isr: IsrStats
    windows: int
    background_max: int
    background_mean: float
    window_periods: int
    background_floor: int

    @property
    def background_fits(self) -> bool:
        """Does the costliest window end fit in the time the ISR leaves in one window?"""
        return self.background_max <= self.background_floor


@dataclass
class RunTrace:
    """What a run produced: per-window records, cycles, memory, events.

    ``kernels`` maps each kernel to cycles per call (min/mean/max); ``isr`` covers whole
    sample periods (sample ISR + photo-switch ISR); ``memory`` is words used per region and
    ``placements`` where each array went; ``events`` counts overflow/underflow, covariance
    resets, keyphasor dropouts, ADC clipping and host-link drops; ``mnemonics`` every
    instruction the run priced (all of them are in cycles.OP_COSTS, or it would have failed);
    ``var_overflows`` the saturations at each named word of per-variable tables (part of
    ``events['overflow']``).
    """

    fmt: str
    model: str
    timer: TimerSetup
    streams: tuple[str, ...]
    labels: tuple[str, ...]
    feature_names: tuple[str, ...]
    windows: list[DiagnosisRecord]
    kernels: dict[str, KernelStats]
    isr: IsrStats
    memory: dict[str, int]
    placements: tuple
    events: dict[str, int]
    samples: int
    mnemonics: tuple[str, ...] = ()
    var_overflows: dict = field(default_factory=dict)
    iss: IsrStats | None = None
    """The iss engine's sample periods: the ISS's cycles for the tapes' code in place of the
    modelled schedule's, the rest of the period (context, acquisition, rails, host link,
    photo-switch ISR) as modelled."""
    iss_kernels: dict = field(default_factory=dict)
    """The iss engine's cycles per kernel: {kernel: (runs, ISS cycles per run)} over every
    stream's runs of the tapes holding it."""
    iss_split: IssSplit | None = None
    """The iss engine's periods with the window end moved to a background loop."""
    iss_image: object = None
    """The iss engine's interrupt-driven image beside the records
    (firmware_model.asmgen.image.ImageCheck; None without the engine, the hardware front end,
    a network or kept records)."""


class Target:
    """A TMS320C32 card running the FDI firmware.

    Parameters
    ----------
    config : TargetConfig
        Clock, memory, timer, front end and number format.
    """

    def __init__(self, config: TargetConfig = TargetConfig()) -> None:
        self.config = config
        self.regions = c32_map(strb0_wait=config.wait_states,
                               iostrb_wait=config.iostrb_wait_states)
        self.status = BootStatus(False, "no tables loaded", None)

    @property
    def tables(self) -> NetworkTables | None:
        """The loaded tables, or None."""
        return self.status.tables

    def boot(self, image: bytes | NetworkTables, *, path: str | None = None) -> BootStatus:
        """Load and validate a tables image; a bad one leaves the target as it was."""
        if isinstance(image, NetworkTables):
            status = BootStatus(True, None, image)
        else:
            status = boot(image, path=path)
        if status.loaded:
            self.status = status
        return status

    def run(self, recordings: Sequence, *, fdi: FdiConfig | None = None,
            names: Sequence[str] | None = None,
            on_record: Callable[[DiagnosisRecord], None] | None = None,
            progress: Callable[[int], None] | None = None) -> RunTrace:
        """Replay recordings through the firmware.

        Parameters
        ----------
        recordings : sequence
            Recording-like objects at the design sample rate.
        fdi : FdiConfig, optional
            Front end to run without tables (window features only); ignored once booted.
        names : sequence of str, optional
            Stream names (default: ``metadata['path']`` or the index).
        on_record : callable, optional
            Called with each DiagnosisRecord as its window ends.
        progress : callable, optional
            Called with the number of samples just processed (per batch step).
        """
        fdi = self.tables.config if self.tables is not None else fdi
        if fdi is None:
            raise FirmwareNotLoaded(f"firmware not loaded ({self.status.reason}) and no "
                                    "front-end configuration given")
        recs = list(recordings)
        if not recs:
            raise ValueError("no recordings given")
        _check_rates(recs, fdi)
        names = tuple(names) if names is not None else tuple(
            str(getattr(r, "metadata", {}).get("path", i)) for i, r in enumerate(recs))
        return TargetRun(self, fdi, recs, names, on_record, progress).trace()


    def stream(self, chunks: Iterable, *, name: str = "stream",
               fdi: FdiConfig | None = None) -> Iterator[DiagnosisRecord]:
        """Replay one long recording given as consecutive chunks, yielding each window's record.

        ``chunks`` are recording-like objects on one time base (each starts where the last
        ended), e.g. read or generated piece by piece; the firmware state carries over from
        chunk to chunk and nothing is retained, so memory stays flat however long the signal.
        When the generator is exhausted, :attr:`last_trace` holds the run's cycle, memory and
        event summary (its ``windows`` list is empty: the records were yielded).
        """
        fdi = self.tables.config if self.tables is not None else fdi
        if fdi is None:
            raise FirmwareNotLoaded(f"firmware not loaded ({self.status.reason}) and no "
                                    "front-end configuration given")
        chunks = iter(chunks)
        first = next(chunks, None)
        if first is None:
            raise ValueError("no samples given")
        handed: list[DiagnosisRecord] = []
        run = TargetRun(self, fdi, [first], (name,), handed.append, None)
        run.keep = False
        fw = run.firmware(1)
        photo = fw.photo_isr_cycles()
        chunk = first
        while chunk is not None:
            _check_rates([chunk], fdi)
            run._replay(fw, [0], [chunk], photo)
            yield from handed
            handed.clear()
            chunk = next(chunks, None)
        run._gather_events(fw)
        self.last_trace = run.trace()


def run(chunks: Iterable, tables: bytes | NetworkTables, *,
        config: TargetConfig = TargetConfig(), name: str = "stream") -> Iterator[DiagnosisRecord]:
    """Stream a recording (consecutive chunks) through a booted target; yields window records.

    A bad tables image raises :class:`TableError` (via the boot status) before any sample runs.
    """
    target = Target(config)
    status = target.boot(tables)
    if not status.loaded:
        raise FirmwareNotLoaded(status.reason)
    return target.stream(chunks, name=name)


def window_features(recordings: Sequence, fdi: FdiConfig, *,
                    config: TargetConfig = TargetConfig(),
                    offsets: Sequence[int] = (0,)) -> list[tuple[np.ndarray, np.ndarray]]:
    """The window features the firmware computes for each recording, by the path
    :meth:`Target.run` takes (acquisition, ADC, keyphasor, chain, lanes, window ends) with the
    front end and format of ``config`` and no network loaded.

    Windows start at the settling time plus each of ``offsets`` (samples; one replay per
    offset, the window grid shifted while the firmware's state runs on unchanged), then every
    ``fdi.window`` samples.  Returns per recording (start sample of each window (W,), from the
    sample its record says ended it; features (W, F) as float64) in start order.
    """
    settle = int(round(config.settle_s * fdi.fs))
    starts: list[list] = [[] for _ in recordings]
    feats: list[list] = [[] for _ in recordings]
    for o in offsets:
        shifted = replace(config, settle_s=(settle + o) / fdi.fs)
        for w in Target(shifted).run(recordings, fdi=fdi).windows:
            rec = recordings[w.stream]          # the window ended at the sample of time w.t
            starts[w.stream].append(int(round((w.t - rec.t0) * rec.fs)) - fdi.window + 1)
            feats[w.stream].append(w.features)
    out = []
    for s, f in zip(starts, feats):
        order = np.argsort(np.asarray(s, dtype=np.int64), kind="stable")
        out.append((np.asarray(s, dtype=np.int64)[order],
                    np.asarray(f, dtype=np.float64).reshape(len(s), -1)[order]))
    return out


class TargetRun:
    """One run: group recordings by length, link, replay each group, gather the trace.

    :meth:`Target.run` and :meth:`Target.stream` make one; :meth:`firmware` and :meth:`inputs`
    are public for host tools that step the firmware themselves (host.ranges' word probe)."""

    def __init__(self, target: Target, fdi: FdiConfig, recs, names, on_record, progress):
        cfg = target.config
        self.cfg, self.fdi, self.tables = cfg, fdi, target.tables
        self.fmt = cfg.fmt or (self.tables.number_format if self.tables else "c3x")
        self.timer = timer0_setup(cfg.rate or fdi.fs, cfg.clock)
        self.adc = card_for(cfg.adc, fdi.adc_range_um)    # the range the tables were trained at
        self.recs, self.names = recs, names
        self.on_record, self.progress = on_record, progress
        self.link = HostLink(cfg.fifo_depth)
        self.settle = int(round(cfg.settle_s * fdi.fs))
        self.events: Counter[str] = Counter()
        self.var_overflows: Counter[str] = Counter()
        self.records: list[DiagnosisRecord] = []
        self.keep = True                       # False when streaming: records are handed out
        self.periods = KernelStats()           # sample-period cycles, kept as running stats
        self.overruns = 0
        self.iss_periods = KernelStats()       # the same, counted by the ISS (engine 'iss')
        self.iss_overruns = 0
        self.iss_isr = KernelStats()           # ISS: the sample ISR without the window end
        self.iss_isr_overruns = 0
        self.iss_background = KernelStats()    # ISS: each window end, run in the background
        self.iss_image = None                  # ISS: the interrupt-driven image's check
        self.regions = target.regions
        self.image: MemoryImage | None = None
        self.ledger: Ledger | None = None
        self.samples = 0
        self.isrs: dict[int, CompiledIsr] = {}   # id(Firmware) -> its compiled ISR

    def trace(self) -> RunTrace:
        if self.keep:                          # a whole run: replay every group first
            groups: dict[int, list[int]] = {}
            for i, r in enumerate(self.recs):
                groups.setdefault(len(r.y1), []).append(i)
            for _, idx in sorted(groups.items()):
                self._group(idx)
        labels = self.tables.network.labels if self.tables else ()
        names = self.tables.selection.names if self.tables else ()
        return RunTrace(self.fmt, self.fdi.model, self.timer, self.names, labels, names,
                        self.records, dict(self.ledger.kernels), self._isr_stats(),
                        self.image.words_used(), self.image.placements,
                        dict(self.events), self.samples, tuple(sorted(self.ledger.seen)),
                        dict(self.var_overflows),
                        self._isr_stats(self.iss_periods, self.iss_overruns)
                        if self.iss_periods.calls else None, self._iss_kernels(),
                        self._iss_split(), self.iss_image)

    def firmware(self, batch: int) -> Firmware:
        """A firmware for ``batch`` streams, linked, its ledger attached and scheduled."""
        hardware = self.cfg.frontend == "hardware"
        fw = Firmware(self.fdi, fmt=self.fmt, batch=batch, settle=self.settle,
                      tables=self.tables, adc=self.adc if hardware else None,
                      tick_s=self.timer.tick_s if hardware else None)
        if self.tables is not None and self.tables.var_formats \
                and self.fmt == self.tables.number_format:
            per_variable(fw, fixed_words(self.fmt), self.tables.formats())
        if self.image is None:
            self.image = link(fw.arrays(), regions=self.regions, policy=self.cfg.placement,
                              pin=self.cfg.pin, sram_words=self.cfg.sram_words)
            iostrb = region_of(DEVICE_ADDRESSES["adc_y1"], self.regions)
            placed = {p.name for p in self.image.placements}
            homes, scratch, literals = (
                {k: self.image.region(a) for k, a in arrays.items() if a in placed}
                for arrays in (HOMES, SCRATCH, LITERALS))
            homes.update(adc=iostrb, hostlink=iostrb)
            reads = {} if fw.net is None else {"sonfin": fw.net.table_reads}
            self.ledger = Ledger(homes, self.image.region("stack"), scratch=scratch,
                                 literals=literals, home_reads=reads)
        fw.attach(self.ledger)
        model_schedules(fw)
        return fw

    def _group(self, idx: list[int]) -> None:
        recs = [self.recs[i] for i in idx]
        fw = self.firmware(len(recs))
        self._replay(fw, idx, recs, fw.photo_isr_cycles())
        self._gather_events(fw)
        if self.cfg.engine == "iss" and self.keep and fw.net is not None \
                and fw.adc is not None:
            from firmware_model.asmgen.image import check_streams  # the assembler and the ISS
            check = check_streams(self, recs, [[r for r in self.records if r.stream == i]
                                               for i in idx])
            self.iss_image = check if self.iss_image is None else self.iss_image + check

    def _replay(self, fw: Firmware, idx: list[int], recs, photo: int) -> None:
        """Every TINT0 of ``recs`` (one batch) through the firmware."""
        y1, y2, pulse, timing = self.inputs(recs)
        isr = self._compiled(fw, y1.size)
        if isr is not None:
            self._replay_blocks(isr, idx, recs, photo, (y1, y2, pulse, timing))
        else:
            self._replay_samples(fw, idx, recs, photo, (y1, y2, pulse, timing))
        self._photo_stats(pulse, photo)
        self.samples += y1.shape[0] * len(recs)

    def _compiled(self, fw: Firmware, samples: int) -> CompiledIsr | None:
        """The compiled ISR of ``fw`` when the engine calls for it (made once per firmware;
        ``samples`` x streams of the first replay decide when its tapes get machine code)."""
        engine = self.cfg.engine
        if engine == "counting" or (engine == "auto" and fw.fmt not in compiled_formats()):
            return None
        if id(fw) not in self.isrs:
            self.isrs[id(fw)] = CompiledIsr(fw, engine=engine, expected=samples,
                                            regions=self.regions)
        return self.isrs[id(fw)]

    def _replay_blocks(self, isr: CompiledIsr, idx, recs, photo: int, inputs) -> None:
        """The compiled ISR over blocks of BLOCK_SAMPLES periods."""
        budget, n = self.timer.budget_cycles, inputs[0].shape[0]
        for a in range(0, n, BLOCK_SAMPLES):
            y1, y2, pulse, timing = (v[a:a + BLOCK_SAMPLES] for v in inputs)
            cycles, outs = isr.block(y1, y2, pulse, timing)
            cycles += photo * pulse.any(axis=1)
            for v, c in zip(*np.unique(cycles, return_counts=True)):
                self.periods.add(int(v), int(c))
            self.overruns += int(np.count_nonzero(cycles > budget))
            if isr.iss_delta is not None:
                iss = cycles + isr.iss_delta
                for v, c in zip(*np.unique(iss, return_counts=True)):
                    self.iss_periods.add(int(v), int(c))
                self.iss_overruns += int(np.count_nonzero(iss > budget))
                alone = iss - isr.iss_window_end
                for v, c in zip(*np.unique(alone, return_counts=True)):
                    self.iss_isr.add(int(v), int(c))
                self.iss_isr_overruns += int(np.count_nonzero(alone > budget))
                for k, _ in outs:
                    self.iss_background.add(int(isr.iss_window_end[k]), 1)
            for k, out in outs:
                self._emit(out, idx, a + k, cycles[k], recs)
            if self.progress is not None:
                self.progress(len(y1))

    def _replay_samples(self, fw: Firmware, idx, recs, photo: int, inputs) -> None:
        """The counting path: one Firmware.sample per period."""
        y1, y2, pulse, timing = inputs
        n, budget = y1.shape[0], self.timer.budget_cycles
        for k in range(n):
            cycles, out = fw.sample(y1[k], y2[k], pulse[k], timing[k])
            if pulse[k].any():
                cycles += photo
            self.periods.add(cycles)
            self.overruns += cycles > budget
            if out is not None:
                self._emit(out, idx, k, cycles, recs)
            if self.progress is not None:
                self.progress(1)

    def inputs(self, recs):
        """The recordings as the ISR reads them, (K, B) each: y1, y2 (ADC codes or um), the
        photo switch's pulse flags and the timer latch's timing."""
        cfg, hardware = self.cfg, self.cfg.frontend == "hardware"
        y = [np.stack([np.asarray(getattr(r, ch), dtype=np.float64) for r in recs], 1)
             for ch in ("y1", "y2")]
        if hardware:
            readings = [adc_codes(v, self.adc) for v in y]
            self.events["adc_clipped"] += int(sum(int(rd.clipped.sum()) for rd in readings))
            y = [rd.codes for rd in readings]
        caps = [capture_pulses(r.keyphasor, t0=r.t0, n=len(r.y1), setup=self.timer, fs=r.fs,
                               latency_cycles=cfg.latency_cycles, ideal=not hardware)
                for r in recs]
        self.events["keyphasor_pulses_dropped"] += sum(c.dropped for c in caps)
        self.events["keyphasor_pulses_overwritten"] += sum(c.overwritten for c in caps)
        pulse = np.stack([c.pulse for c in caps], 1)
        timing = np.stack([c.ticks if hardware else c.delta for c in caps], 1)
        return y[0], y[1], pulse, timing

    def _emit(self, out, idx, k, cycles, recs) -> None:
        for j, i in enumerate(idx):
            dec = None if out.decision is None else int(out.decision[j])
            label = None if dec is None else UNDECIDED_LABEL if dec == UNDECIDED \
                else self.tables.network.labels[dec]
            rec = DiagnosisRecord(
                stream=i, window=out.index, t=float(recs[j].t0 + k / recs[j].fs), decision=dec,
                label=label, scores=() if out.scores is None else tuple(out.scores[j].tolist()),
                features=tuple(out.features[j].tolist()), alarm=bool(out.alarm[j]),
                cycles=int(cycles), keyphasor_lost=bool(out.keyphasor_lost[j]),
                reason=reason_text(out.reason[j]) if dec == UNDECIDED else None,
                reason_word=int(out.reason[j]) if dec == UNDECIDED else 0)
            self.link.push(rec)                # each stream is one card: the PC drains
            for got in self.link.drain():      # its FIFO after every window
                if self.keep:
                    self.records.append(got)
                if self.on_record is not None:
                    self.on_record(got)

    def _photo_stats(self, pulse: np.ndarray, photo: int) -> None:
        stats = self.ledger.kernels.setdefault("photo_isr", KernelStats())
        stats.add(photo, int(np.count_nonzero(pulse.any(axis=1))))

    def _gather_events(self, fw: Firmware) -> None:
        ev = self.events
        ev.update(fw.events)
        ev.update({k: int(v) for k, v in fw.ar.events.items()})
        self.var_overflows.update(getattr(fw.ar, "var_overflows", {}))
        ev["keyphasor_glitches"] += int(np.sum(fw.ar.decode(fw.kp.glitches)))
        for r in fw.chain["rls"]:
            ev["rls_covariance_resets"] += int(np.sum(r.resets))
            ev["rls_bad_denominators"] += int(np.sum(r.bad_denominators))
        ev["hostlink_dropped"] = self.link.dropped

    def _isr_stats(self, p: KernelStats | None = None, overruns: int | None = None) -> IsrStats:
        """The sample periods' stats (default: the modelled ones)."""
        p = self.periods if p is None else p
        overruns = self.overruns if overruns is None else overruns
        budget = self.timer.budget_cycles
        return IsrStats(p.calls, p.min, p.mean, p.max, budget, int(overruns),
                        100.0 * p.mean / budget, 100.0 * p.max / budget)

    def _iss_split(self) -> IssSplit | None:
        """The iss engine's counts with the window end in a background loop (None without)."""
        if not self.iss_isr.calls:
            return None
        isr, bg = self._isr_stats(self.iss_isr, self.iss_isr_overruns), self.iss_background
        n = int(self.fdi.window)
        return IssSplit(isr, bg.calls, bg.max if bg.calls else 0, bg.mean if bg.calls else 0.0,
                        n, n * (isr.budget - isr.max))

    def _iss_kernels(self) -> dict:
        """{kernel: (runs, ISS cycles per run)} over the iss engine's tapes (none otherwise)."""
        total, runs = Counter(), Counter()
        for isr in self.isrs.values():
            if not isr.on_iss:
                continue
            for tape in (isr.head, isr.tape, isr.ends):
                for name, c in tape.section_cycles().items():
                    total[name] += c
                    runs[name] += tape.runs
        return {name: (runs[name], total[name] / runs[name]) for name in total if runs[name]}


def _check_rates(recs, fdi: FdiConfig) -> None:
    for i, r in enumerate(recs):
        if abs(r.fs - fdi.fs) > 1e-9 * fdi.fs:
            where = getattr(r, "metadata", {}).get("path", f"recording {i}")
            raise ValueError(f"{where}: sample rate {r.fs:.9g} Hz, the firmware is designed "
                             f"for {fdi.fs:.9g} Hz (the tables' rate; a timer --rate does not "
                             f"change it): rotorfdi resample {where} --fs {fdi.fs:.9g} "
                             "--out NEW.csv")
