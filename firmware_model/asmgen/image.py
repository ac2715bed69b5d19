"""The firmware as one interrupt-driven image on the ISS: the photo-switch ISR under INT0, the
sample ISR under timer 0 at the sample rate, the window end and the decision in a background
loop, the diagnosis records on the host link (docs/asmgen.md "The interrupt-driven image").

The image holds the three programs of :func:`firmware_model.asmgen.build.build` -- each path
ending in ``RETS`` instead of ``IDLE``, so each is a subroutine -- and the wrapper of
:mod:`firmware_model.asmgen.wrapper` (vectors, reset, the two ISRs, the background loop).  On
the chip: the acquisition (ADC codes on IOSTRB to micrometre words, the photo switch's timer-1
latch to the keyphasor's delta), the rail counts and the keyphasor flag of the window, the
decision (the first largest score, the undecided rule, the alarm) and the record in
firmware_model.hostlink's words.  The host gives the ISS the ADC codes and the photo-switch
edges, nothing else.  The comparison is tests/test_iss_image.py; the counts are
docs/firmware.md "The interrupt-driven image".
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from dsp.formats import c3x
from dsp.window_stats import window_inverse

from ..asm import Program, assemble
from .build import ONCHIP_DATA, ONCHIP_WORDS, STACK_WORDS, place
from .generate import AsmKernel, generate
from .layout import M32, hi_lo
from .regs import REGISTERS
from .wrapper import SAVED, VARS, wrapper_source

__all__ = ["FirmwareImage", "ImageRun", "ImageCheck", "build_image", "run_image",
           "image_inputs", "model_on_latches", "check_streams", "record_words"]

VECTORS = 0x000000
PROGRAMS_AT = 0x000100           # the three programs from here (build.place), the wrapper after
HEADER_WORDS = 4                 # firmware_model.hostlink: window, sample, class, alarm
CLEARED = ("win.m", "win.s", "win.p", "win.b")
"""The lanes the background clears at a window end (isr_tape's ``cleared``): the Welford,
order-mean and moment accumulators."""


@dataclass
class FirmwareImage:
    """The image: ``words`` {address: word}; ``programs`` {name: (AsmKernel, Program)};
    ``wrapper`` its Program; ``vars`` the sample ISR's words' addresses; ``isr_code`` the
    address ranges of the sample ISR's code (``background_code`` the background's,
    ``photo_code`` the photo-switch ISR's);
    ``period`` timer 0's period register; ``settle`` samples; ``window`` samples;
    ``inv_table`` the 1/n table's base (two words an entry); ``stack`` the stack's first word
    (STACK_WORDS of them); ``pulse_word`` {program: its pulse input's address};
    ``record_words`` a record's host-link words."""

    words: dict[int, int]
    programs: dict[str, tuple[AsmKernel, Program]]
    wrapper: Program
    vars: dict[str, int]
    isr_code: tuple[tuple[int, int], ...]
    background_code: tuple[tuple[int, int], ...]
    photo_code: tuple[tuple[int, int], ...]
    period: int
    settle: int
    window: int
    inv_table: int
    stack: int
    wrapper_source: str
    pulse_word: dict[str, int]
    record_words: int

    def data_word(self, name: str, offset: int) -> int:
        """The address of layout word ``offset`` of program ``name``'s data."""
        asm, prog = self.programs[name]
        return prog.symbols["D"] + asm.layout.word(offset)


def _words_of(asm: AsmKernel, name: str) -> list[int]:
    """Layout offsets of input ``name`` of a program: (hi, lo) of a value, (word,) of a flag."""
    ker, lay = asm.kernel, asm.layout
    v = dict(zip(ker.input_names[0], (int(s) for s in ker.input_slots[0])))
    if name in v:
        return [lay.hi(v[name]), lay.lo(v[name])]
    i = dict(zip(ker.input_names[1], (int(s) for s in ker.input_slots[1])))
    return [lay.i(i[name])]


def _state_words(asm: AsmKernel) -> dict[str, list[int]]:
    """{state: its layout offsets} ((hi, lo) of a value, (word,) of an integer)."""
    ker, lay = asm.kernel, asm.layout
    out = {n: [lay.hi(int(s)), lay.lo(int(s))]
           for n, s in zip(ker.state_names[0], ker.state_slots[0])}
    out.update({n: [lay.i(int(s))] for n, s in zip(ker.state_names[1], ker.state_slots[1])})
    return out


def build_image(fw, *, period: int, onchip: bool = True) -> FirmwareImage:
    """The image of firmware ``fw`` (a c3x Firmware with its tables and the hardware front
    end, as a run makes it: its settling time and window), timer 0's ``period`` register for
    the sample rate; ``onchip`` False keeps every program's data in STRB0 (the sample ISR's
    words and the stack stay on chip)."""
    from ..isr_tapes import ends_tape, isr_tape
    if fw.adc is None or fw.tick_s is None or fw.net is None:
        raise ValueError("the image needs the hardware front end (ADC and timer latch) and "
                         "a network")
    tapes = {"isr_settling": isr_tape(fw, False), "isr": isr_tape(fw, True, cleared=True),
             "window_end": ends_tape(fw)}
    kernels = {n: generate(t, stop="RETS", registers=SAVED if n == "window_end" else REGISTERS)
               for n, t in tapes.items()}
    need = len(VARS) + STACK_WORDS      # the sample ISR's words and the stack stay on chip
    bases = place({n: (k.code_words, k.data_words) for n, k in kernels.items()},
                  start=PROGRAMS_AT, onchip=onchip, room=ONCHIP_WORDS - need)
    programs = {n: (k, assemble(k.source, {".text": bases[n][0], ".data": bases[n][1]},
                                path=f"{n}.asm")) for n, k in kernels.items()}
    end = max(a for _, p in programs.values() for a in p.image() if a < ONCHIP_DATA)
    wrapper_at = (end + 0x100) & ~0xFF
    chip_used = sum(k.data_words for n, k in kernels.items() if bases[n][1] == ONCHIP_DATA)
    var_at = ONCHIP_DATA + chip_used
    vars_ = {v: var_at + j for j, v in enumerate(VARS)}
    stack = var_at + len(VARS)
    ctx = _context(fw, kernels, programs, bases, vars_, stack, period)
    source = wrapper_source(ctx)
    code = len(assemble(source, {".text": wrapper_at, ".data": 0, "vectors": VECTORS},
                        path="wrapper.asm").sections[".text"])           # its size, then its place
    wrapper_data = (wrapper_at + code + 0xFF) & ~0xFF
    if wrapper_data + 0x100 > 0x10000:       # its words are read with DP = 0
        raise ValueError(f"the wrapper's words at 0x{wrapper_data:06X}: past DP page 0")
    wrapper = assemble(source, {".text": wrapper_at, ".data": wrapper_data, "vectors": VECTORS},
                       path="wrapper.asm")
    inv_table = wrapper_data + 0x100
    words = {}
    for part in (*(p for _, p in programs.values()), wrapper):
        image_words = part.image()
        clash = words.keys() & image_words.keys()
        if clash:
            raise ValueError(f"the image's parts overlap at 0x{min(clash):06X}")
        words.update(image_words)
    inv = window_inverse(np.arange(1, fw.win.n_window + 1), ar=fw.ar)     # 1/n, as the ISR's
    for j, r in enumerate(np.asarray(inv).ravel()):
        words[inv_table + 2 * j], words[inv_table + 2 * j + 1] = hi_lo(int(r))
    lo, hi = fw.adc.code_range
    initial = {"inv": inv_table, "per": period, "um": int(c3x.encode(fw.adc.um_per_code)),
               "tk": int(c3x.encode(fw.tick_s)), "rlo": lo, "rhi": hi}
    for n, a in vars_.items():
        words[a] = int(initial.get(n, 0)) & M32
    sym = wrapper.symbols
    isr_code = ((sym["tint0"], sym["tint0_end"] - 1),
                *((bases[n][0], bases[n][0] + kernels[n].code_words - 1)
                  for n in ("isr_settling", "isr")))
    bg = ((sym["background"], sym["background_end"] - 1),
          (bases["window_end"][0], bases["window_end"][0] + kernels["window_end"].code_words - 1))
    pulse = {n: ctx.inputs[n]["pulse"][0] for n in ("isr_settling", "isr")}
    record = HEADER_WORDS + len(ctx.score_words) + len(fw.tables.selection.indices)
    photo = ((sym["int0"], sym["int0_end"] - 1),)
    return FirmwareImage(words, programs, wrapper, vars_, isr_code, bg, photo, period,
                         fw.settle, fw.win.n_window, inv_table, stack, source, pulse, record)


def _context(fw, kernels, programs, bases, vars_, stack, period) -> SimpleNamespace:
    """What the wrapper's source needs: the programs' entries, input and output words, the
    copies at the handover and at a window end, the sample ISR's words."""
    at = lambda n, off: bases[n][1] + kernels[n].layout.word(off)       # noqa: E731
    inputs = {n: {inp: [at(n, o) for o in _words_of(kernels[n], inp)]
                  for inp in (("pulse", "delta", "y1", "y2") +
                              (("inv_n", "first") if n == "isr" else ()))}
              for n in ("isr_settling", "isr")}
    for n in inputs:                   # a memory word's hi, where the program reads it
        ker = kernels[n].kernel
        slot = dict(zip(ker.input_names[0], (int(s) for s in ker.input_slots[0])))
        for inp in ("delta", "y1", "y2"):
            if slot[inp] not in kernels[n].hi_read:
                inputs[n][inp][0] = None
    lay_isr, ends = kernels["isr"].layout, kernels["window_end"]
    head_state = _state_words(kernels["isr_settling"])
    handover = [(at("isr_settling", f), (at("isr", t),), False)
                for n, offs in _state_words(kernels["isr"]).items() if n in head_state
                for f, t in zip(head_state[n], offs)]
    outs = set(kernels["isr"].kernel.output_slots[0][0])
    lane_copies = []
    for name in ends.kernel.input_spec:
        src = f"win.{name}"
        if src not in outs:
            raise ValueError(f"the window end's input {name} is not an output of the ISR")
        hi, lo = _words_of(ends, name)
        lane_copies.append((at("isr", lay_isr.out_at[src] + 1),
                            (at("window_end", hi), at("window_end", lo)), True))
    zero = hi_lo(int(fw.ar.encode(0.0)))
    clears = [(at("isr", off), zero[j] if len(offs) == 2 else zero[1])
              for n, offs in _state_words(kernels["isr"]).items()
              if n.startswith(CLEARED) for j, off in enumerate(offs)]
    value = lambda n: at("window_end", ends.layout.out_at[n] + 1)     # noqa: E731  (its word)
    names = ends.kernel.output_slots[0][0]
    n_feat = sum(nm.startswith("f") for nm in names)
    return SimpleNamespace(
        fw=fw, stack=stack, period=period, var=vars_, inputs=inputs,
        entry={n: f"0x{p.symbols['start']:06X}" for n, (_, p) in programs.items()},
        outputs={n: at("isr", lay_isr.out_at[n]) for n in ("valid", "lost")},
        handover=handover, lane_copies=lane_copies, clears=clears, zero=zero,
        score_words=[value(f"score{o}") for o in range(sum(nm.startswith("score")
                                                           for nm in names))],
        feature_words=[value(f"f{i}") for i in range(n_feat)],
        flat_word=int(c3x.encode(fw.flat)))


@dataclass
class ImageRun:
    """What the image did over a recording: the host-link records (one row of words each);
    per sample period the sample ISR's cycles (entry included), the pulse flag and the ticks
    the sample ISR took from the photo switch's latch; the background's cycles per window end;
    TINT0s taken and missed; timer 0's start in cycles after timer 1's (``timer_offset``); the
    photo-switch ISR's cycles over every INT0 taken (``photo_cycles``, entries included) and
    their number (``photo_calls``)."""

    records: np.ndarray
    isr_cycles: np.ndarray
    pulse: np.ndarray
    ticks: np.ndarray
    background_cycles: list[int]
    interrupts: int
    missed: int
    timer_offset: int
    photo_cycles: int
    photo_calls: int


def image_inputs(run, rec):
    """What the ISS's devices get for ``rec`` (one stream) -- the ADC codes (samples, 2), as the
    card reads them, and the photo switch's pulse times (s, on the recording's time base) --
    and the model's pulse flags and ticks (its constant-latency latch) for comparison."""
    y1, y2, pulse, ticks = run.inputs([rec])
    codes = np.stack([np.asarray(y1).reshape(-1), np.asarray(y2).reshape(-1)], axis=1)
    return (codes, np.asarray(rec.keyphasor, np.float64), np.asarray(pulse).reshape(-1),
            np.asarray(ticks).reshape(-1))


def run_image(img: FirmwareImage, codes: np.ndarray, pulse_times: np.ndarray, *, t0: float,
              regions, state: dict, f_h1: float) -> ImageRun:
    """Load the image (with ``state``: {program: {state name: words}} written into its state
    words, as the loader's initial data), reset, and run the ADC ``codes`` and the photo
    switch's pulses at ``pulse_times`` (s; the first sample's instant is ``t0``; f(H1)
    ``f_h1``): one timer-0 period at a time, each to half a period past its TINT0; a window
    end still in the background after the last sample's half period is not sent."""
    from ..iss import Machine
    from ..iss import layout as L
    from ..iss.interrupts import pulse_edges
    m = Machine(regions)
    words = dict(img.words)
    for name, values in state.items():
        asm, _ = img.programs[name]
        slots = _state_words(asm)
        for n, r in values.items():
            offs, r = slots[n], np.asarray(r).reshape(-1)[0]      # one stream
            if len(offs) == 2:
                hi, lo = hi_lo(int(r))
                words[img.data_word(name, offs[0])] = hi
                words[img.data_word(name, offs[1])] = lo
            else:
                words[img.data_word(name, offs[0])] = int(r) & M32
    m.load(words)
    m.devices(host_words=1 << 20)
    m.reset()
    two_p = 2 * img.period
    m.run(10**5, until=two_p // 2)              # reset: both timers started, the loop idles
    go0, go1 = (int(m.ctl[L.K_TIMER + t * L.TIMER_SLOTS + L.T_BASE_CYCLE]) for t in (0, 1))
    offset = go0 - go1                           # sample k's instant: 2 P (k + 1) after timer 0
    start = t0 - two_p / f_h1                   # timer 0's start: a period before sample 0
    times = np.asarray(pulse_times, np.float64)
    edges = pulse_edges(times[times >= start], f_h1=f_h1, t0=start) + offset
    m.devices(adc=codes, pulses=edges, host_words=1 << 20)
    n = len(codes)
    rows, bg_rows = m.profile_index(img.isr_code), m.profile_index(img.background_code)
    isr, bg, last, bg_before = np.zeros(n, np.int64), [], 0, 0
    pulse, ticks = np.zeros(n, bool), np.zeros(n, np.int64)
    for k in range(n):          # TINT0 k at 2 P (k + 1) after timer 0: stop half a period on
        m.run(10**7, until=go0 + two_p * (k + 1) + two_p // 2)
        done = int(m.profile_rows[rows].sum())
        isr[k] = done - last + m.interrupt_entry
        last = done
        b = int(m.profile_rows[bg_rows].sum())
        if b - bg_before > 0:
            bg.append(b - bg_before)
        bg_before = b
        prog = "isr_settling" if k < img.settle else "isr"
        pulse[k] = m.read(img.pulse_word[prog]) != 0
        ticks[k] = np.int64(np.int32(np.uint32(m.read(img.vars["ticks"]))))
    host = m.host_link().astype(np.int64)
    records = host[:len(host) // img.record_words * img.record_words].reshape(
        -1, img.record_words)
    taken = m.interrupts()
    photo = int(m.profile_rows[m.profile_index(img.photo_code)].sum()) + \
        taken.get("INT0", 0) * m.interrupt_entry
    return ImageRun(records, isr, pulse, ticks, bg, taken.get("TINT0", 0), m.missed_events,
                    offset, photo, taken.get("INT0", 0))


def model_on_latches(config, tables, rec, pulse: np.ndarray, ticks: np.ndarray):
    """The c3x model's run (TargetConfig ``config``, its engine set to the tape interpreter;
    ``tables``) of ``rec`` (its ADC codes) with the photo switch's pulse flags and ticks as the
    image took them: the model's latch has a constant latency (firmware_model.timer), the
    chip's varies with what the CPU is doing when the edge comes."""
    from dataclasses import replace

    from ..target import Target, TargetRun
    target = Target(replace(config, engine="interp"))
    target.boot(tables)

    class _Latched(TargetRun):
        def inputs(self, recs):
            y1, y2, _, _ = super().inputs(recs)
            return y1, y2, pulse.reshape(-1, 1), ticks.reshape(-1, 1)

    return _Latched(target, target.tables.config, [rec], ("r",), None, None).trace()


@dataclass(frozen=True)
class ImageCheck:
    """The interrupt-driven image run beside a run's records (``rotorfdi run --engine iss``):
    ``streams`` recordings, ``windows`` records; ``equal`` every host-link word the run's
    record (hostlink.encode_record) -- else ``equal_given_latches``, the model run once more on
    the chip's latches (:func:`model_on_latches`); ``pulses`` taken and ``latches_differ``
    samples whose pulse or ticks the chip took otherwise than the model's constant-latency
    latch; the sample ISR's worst, total cycles over ``samples`` periods, the window end's
    worst in the background, TINT0s missed; the photo-switch ISR's cycles over its
    ``photo_calls`` calls."""

    streams: int
    windows: int
    equal: bool
    equal_given_latches: bool
    pulses: int
    latches_differ: int
    isr_max: int
    isr_total: int
    samples: int
    background_max: int
    missed: int
    photo_cycles: int
    photo_calls: int

    def __add__(self, other: ImageCheck) -> ImageCheck:
        return ImageCheck(self.streams + other.streams, self.windows + other.windows,
                          self.equal and other.equal,
                          self.equal_given_latches and other.equal_given_latches,
                          self.pulses + other.pulses, self.latches_differ + other.latches_differ,
                          max(self.isr_max, other.isr_max), self.isr_total + other.isr_total,
                          self.samples + other.samples,
                          max(self.background_max, other.background_max),
                          self.missed + other.missed, self.photo_cycles + other.photo_cycles,
                          self.photo_calls + other.photo_calls)


def check_streams(run, recs, records) -> ImageCheck:
    """Each recording of ``recs`` (a TargetRun's group, c3x tables) through the image, its
    host-link words against ``records[i]`` (the run's records of stream i)."""
    fw = run.firmware(1)
    img = build_image(fw, period=run.timer.period)
    state = _initial_state(fw)
    sel = run.tables.selection.indices
    total, events = None, Counter(run.events)  # the run has counted its inputs' events
    for rec, mine in zip(recs, records):
        codes, times, pulse, ticks = image_inputs(run, rec)
        got = run_image(img, codes, times, t0=rec.t0, regions=run.regions, state=state,
                        f_h1=2 * run.timer.f_timer)
        equal = _same(got.records, mine, rec, sel)
        given = equal or _same(got.records, model_on_latches(
            run.cfg, run.tables, rec, got.pulse, got.ticks).windows, rec, sel)
        one = ImageCheck(1, len(got.records), equal, given, int(got.pulse.sum()),
                         int(np.count_nonzero((got.pulse != pulse) | (got.ticks != ticks))),
                         int(got.isr_cycles.max()), int(got.isr_cycles.sum()),
                         len(got.isr_cycles), max(got.background_cycles, default=0), got.missed,
                         got.photo_cycles, got.photo_calls)
        total = one if total is None else total + one
    run.events.clear()
    run.events.update(events)
    return total


def _initial_state(fw) -> dict:
    from ..compiled_isr import tape_state
    from ..isr_tapes import isr_tape
    return {"isr_settling": tape_state(fw, isr_tape(fw, False)),
            "isr": tape_state(fw, isr_tape(fw, True, cleared=True))}


def record_words(records, rec, selection) -> np.ndarray:
    """The host-link words the image should send for ``records`` (a run's records of ``rec``,
    one stream): hostlink.encode_record of each, its sample index from its time."""
    from ..hostlink import encode_record
    return np.array([encode_record(w, sample=int(round((w.t - rec.t0) * rec.fs)),
                                   selection=selection) for w in records])


def _same(words: np.ndarray, records, rec, selection) -> bool:
    want = record_words(records, rec, selection)
    return want.shape == words.shape and bool(np.array_equal(want, words))
