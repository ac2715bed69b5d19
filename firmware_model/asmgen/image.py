"""The firmware as one interrupt-driven image on the ISS: the sample ISR under timer 0 at the
sample rate, the window end in a background loop, the results on the host link
(docs/asmgen.md "The interrupt-driven image").

The image holds the three programs of :func:`firmware_model.asmgen.build.build` -- each path
ending in ``RETS`` instead of ``IDLE``, so each is a subroutine -- and a wrapper written here:

* **reset**: stack, DP, timer 0's period for the sample rate, TINT0 enabled, timer 0 started;
  then the background loop.
* **TINT0, the sample ISR**: ST, DP, AR0-AR2 and R0-R7 (40 bits: PUSH and PUSHF) saved; the
  sample's input words copied from the staging ring (``*AR0++``) into the program's input
  slots; during the settling time ``CALL isr_settling``, after it the window count advanced
  (1/n from a table, the first-sample flag) and ``CALL isr``; at a window's last sample the
  handover flag set; the context restored, ``RETI``.
* **background**: ``IDLE`` until a flag is set.  At the end of the settling time it copies the
  state words the settled ISR takes over from the settling ISR's; at a window end it copies the
  window lanes' accumulators into the window-end program's input words -- with interrupts
  held off, one sample period's time at most, before the next sample restarts them -- then,
  interrupts on again, ``CALL window_end`` and writes each feature's and score's two words to
  the host link.

What the image does not yet do on the chip (the host stages it): the acquisition (the ADC
codes as micrometre words), the photo switch's latch and the keyphasor's pulse and delta words
are the c3x model's, written per sample into the staging ring; the decision (the argmax of the
scores) and the window flags are the host's.  The comparison is
tests/test_iss_image.py; the counts are docs/firmware.md "The interrupt-driven image".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.window_stats import window_inverse

from ..asm import Program, assemble
from ..memmap import DEVICE_ADDRESSES, PERIPHERAL_REGISTERS
from .build import ONCHIP_DATA, ONCHIP_WORDS, STACK_WORDS, place
from .generate import AsmKernel, generate
from .layout import M32, hi_lo, image

__all__ = ["FirmwareImage", "ImageRun", "build_image", "run_image", "stage_inputs", "STAGED"]

VECTORS = 0x000000
PROGRAMS_AT = 0x000100           # the three programs from here (build.place), the wrapper after
GIE = 0x2000                     # ST bit 13
TINT0_IE = 0x100                 # IE bit 8
TIMER_GO = 0x2C0                 # CLKSRC | HLD_ | GO, pulse mode (tests/test_iss_interrupts.py)
STAGED = ("pulse", "delta", "y1", "y2")
"""The inputs the host stages per sample, in ring order (pulse: 1 word; the others: hi, lo)."""
STAGE_WORDS = 7
REGISTERS = tuple(f"R{i}" for i in range(8))
VARS = ("count", "k", "flag", "ring", "inv")     # the wrapper's words


@dataclass
class FirmwareImage:
    """The image: ``words`` {address: word}; ``programs`` {name: (AsmKernel, Program)};
    ``wrapper`` its Program; ``vars`` the wrapper's words' addresses; ``ring`` the staging
    ring's base; ``isr_code`` the address ranges of the sample ISR's code; ``period`` timer 0's
    period register; ``settle`` samples; ``window`` samples; ``inv_table`` the 1/n table's
    base (two words an entry); ``stack`` the stack's first word (STACK_WORDS of them)."""

    words: dict[int, int]
    programs: dict[str, tuple[AsmKernel, Program]]
    wrapper: Program
    vars: dict[str, int]
    ring: int
    isr_code: tuple[tuple[int, int], ...]
    background_code: tuple[tuple[int, int], ...]
    period: int
    settle: int
    window: int
    inv_table: int
    stack: int
    wrapper_source: str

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


def _page(address: int) -> str:
    return f"\tLDI {address >> 16}, DP"


def _copies(pairs: list[tuple[int, tuple[int, ...], bool]]) -> list[str]:
    """Word copies ``(from, to words, hi)`` eight at a time through R0-R7, DP set at each page
    change: the word to the last of ``to``, and with ``hi`` its ``>> 8`` to the first (a word
    input's hi, the image it has read as a register: docs/asmgen.md "Memory layout")."""
    code, page = [], None

    def on(address):
        nonlocal page
        if address >> 16 != page:
            page = address >> 16
            code.append(_page(address))

    for j in range(0, len(pairs), 8):
        chunk = pairs[j:j + 8]
        for r, (src, _, _) in enumerate(chunk):
            on(src)
            code.append(f"\tLDI @0x{src:06X}, R{r}")
        for r, (_, dst, hi) in enumerate(chunk):
            on(dst[-1])
            code.append(f"\tSTI R{r}, @0x{dst[-1]:06X}")
            if hi:
                code += [f"\tLSH -8, R{r}", f"\tSTI R{r}, @0x{dst[0]:06X}"]
    return code


def build_image(fw, *, period: int, onchip: bool = True) -> FirmwareImage:
    """The image of firmware ``fw`` (a c3x Firmware with its tables, as a run makes it: its
    settling time and window), timer 0's ``period`` register for the sample rate; ``onchip``
    False keeps every program's data in STRB0 (the wrapper's words and stack stay on chip)."""
    from ..isr_tapes import ends_tape, isr_tape
    tapes = {"isr_settling": isr_tape(fw, False), "isr": isr_tape(fw, True),
             "window_end": ends_tape(fw)}
    kernels = {n: generate(t, stop="RETS") for n, t in tapes.items()}
    bases = place({n: (k.code_words, k.data_words) for n, k in kernels.items()},
                  start=PROGRAMS_AT, onchip=onchip)
    programs = {n: (k, assemble(k.source, {".text": bases[n][0], ".data": bases[n][1]},
                                path=f"{n}.asm")) for n, k in kernels.items()}
    end = max(a for _, p in programs.values() for a in p.image() if a < ONCHIP_DATA)
    wrapper_at = (end + 0x100) & ~0xFF
    chip_used = kernels["isr"].data_words if bases["isr"][1] == ONCHIP_DATA else 0
    free, need = ONCHIP_WORDS - chip_used, len(VARS) + STACK_WORDS
    if free < need:                     # the wrapper's words and the stack on chip
        raise ValueError(f"{free} words of RAM0/RAM1 left beside the sample ISR's data: the "
                         f"wrapper's words and stack need {need}")
    var_at = ONCHIP_DATA + chip_used
    vars_ = {v: var_at + j for j, v in enumerate(VARS)}
    stack = var_at + len(VARS)
    at = lambda n, off: bases[n][1] + kernels[n].layout.word(off)       # noqa: E731
    source = _wrapper(fw, kernels, programs, at, vars_, stack, period)
    code = len(assemble(source, {".text": wrapper_at, ".data": 0, "vectors": VECTORS},
                        path="wrapper.asm").sections[".text"])           # its size, then its place
    wrapper_data = (wrapper_at + code + 0xFF) & ~0xFF
    if wrapper_data + 0x100 > 0x10000:       # reset reads its constants with DP = 0
        raise ValueError(f"the wrapper's constants at 0x{wrapper_data:06X}: past DP page 0")
    wrapper = assemble(source, {".text": wrapper_at, ".data": wrapper_data, "vectors": VECTORS},
                       path="wrapper.asm")
    inv_table = wrapper_data + 0x100
    ring = (inv_table + 2 * fw.win.n_window + 0xFF) & ~0xFF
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
    words[vars_["ring"]] = ring
    words[vars_["inv"]] = inv_table
    for n in ("count", "k", "flag"):
        words[vars_[n]] = 0
    sym = wrapper.symbols
    isr_code = ((sym["tint0"], sym["tint0_end"] - 1),
                *((bases[n][0], bases[n][0] + kernels[n].code_words - 1)
                  for n in ("isr_settling", "isr")))
    bg = ((sym["background"], sym["background_end"] - 1),
          (bases["window_end"][0], bases["window_end"][0] + kernels["window_end"].code_words - 1))
    return FirmwareImage(words, programs, wrapper, vars_, ring, isr_code, bg, period,
                         fw.settle, fw.win.n_window, inv_table, stack, source)


def _wrapper(fw, kernels, programs, at, vars_, stack, period) -> str:
    """The wrapper's source: vectors, reset, the TINT0 ISR, the background loop."""
    v = {n: f"@0x{a:06X}" for n, a in vars_.items()}
    vpage = _page(next(iter(vars_.values())))
    t0 = PERIPHERAL_REGISTERS["timer0_ctrl"]
    ent = {n: f"0x{p.symbols['start']:06X}" for n, (_, p) in programs.items()}

    def stage(name):                      # the staged inputs into program ``name``'s slots
        slots = [at(name, off) for inp in STAGED for off in _words_of(kernels[name], inp)]
        pages = {a >> 16 for a in slots}
        if len(pages) != 1:
            raise ValueError(f"{name}: its input words span pages {sorted(pages)}")
        return [_page(slots[0])] + [line for a in slots for line in
                                    ("\tLDI *AR0++, R0", f"\tSTI R0, @0x{a:06X}")]

    inv_hi, inv_lo = (at("isr", o) for o in _words_of(kernels["isr"], "inv_n"))
    (first,) = (at("isr", o) for o in _words_of(kernels["isr"], "first"))
    head_state = _state_words(kernels["isr_settling"])
    handover = [(at("isr_settling", f), (at("isr", t),), False)
                for n, offs in _state_words(kernels["isr"]).items() if n in head_state
                for f, t in zip(head_state[n], offs)]
    lay_isr, ends = kernels["isr"].layout, kernels["window_end"]
    outs = set(kernels["isr"].kernel.output_slots[0][0])
    lane_copies = []
    for name in ends.kernel.input_spec:
        src = f"win.{name}"
        if src not in outs:
            raise ValueError(f"the window end's input {name} is not an output of the ISR")
        src_lo = at("isr", lay_isr.out_at[src] + 1)
        hi, lo = _words_of(ends, name)
        lane_copies.append((src_lo, (at("window_end", hi), at("window_end", lo)), True))
    host = DEVICE_ADDRESSES["hostlink_fifo"]
    send = []
    for n in ends.kernel.output_slots[0][0]:             # features, scores: (hi, lo) each
        off = ends.layout.out_at[n]
        for w in (at("window_end", off), at("window_end", off + 1)):
            send += [_page(w), f"\tLDI @0x{w:06X}, R0", "\tSTI R0, *AR2"]
    # SP, the timer's address and period, the host link's address: 24-bit values, from words
    lines = [
        '\t.sect "vectors"',
        "\t.word reset",
        *["\t.word 0"] * 8,
        "\t.word tint0",
        "\t.text",
        "reset\tLDI 0, DP",
        "\tLDI @k_stack, SP",
        "\tLDI @k_timer, AR1",
        "\tLDI @k_host, AR2",
        "\tLDI @k_period, R0",
        "\tSTI R0, *+AR1(8)",
        f"\tLDI {TINT0_IE}, IE",
        "\tLDI @k_go, R0",
        "\tSTI R0, *AR1",
        "background",
        "\tIDLE",
        vpage,
        f"\tLDI {v['flag']}, R0",
        "\tBZ background",
        f"\tANDN {GIE}, ST",
        "\tCMPI 2, R0",
        "\tBEQ handover",
        *_copies(lane_copies),
        vpage,
        "\tLDI 0, R0",
        f"\tSTI R0, {v['flag']}",
        f"\tOR {GIE}, ST",
        f"\tCALL {ent['window_end']}",
        *send,
        "\tBR background",
        "handover",
        *_copies(handover),
        vpage,
        "\tLDI 0, R0",
        f"\tSTI R0, {v['flag']}",
        f"\tOR {GIE}, ST",
        "\tBR background",
        "background_end",
        "tint0",
        "\tPUSH ST", "\tPUSH DP",             # AR0, AR1: the background does not use them
        *[f"\t{op} {r}" for r in REGISTERS for op in ("PUSH", "PUSHF")],
        vpage,
        f"\tLDI {v['ring']}, AR0",
        f"\tLDI {v['k']}, R0",
        "\tADDI 1, R0",
        f"\tSTI R0, {v['k']}",
        f"\tCMPI {fw.settle}, R0",
        "\tBGT settled",
        *stage("isr_settling"),
        vpage,
        f"\tSTI AR0, {v['ring']}",
        f"\tCALL {ent['isr_settling']}",
        vpage,
        f"\tLDI {v['k']}, R0",
        f"\tCMPI {fw.settle}, R0",
        "\tBNE leave",
        "\tLDI 2, R0",
        f"\tSTI R0, {v['flag']}",
        "\tBR leave",
        "settled",
        *stage("isr"),
        vpage,
        f"\tSTI AR0, {v['ring']}",
        f"\tLDI {v['count']}, R0",
        f"\tCMPI {fw.win.n_window}, R0",
        "\tLDIEQ 0, R0",
        "\tADDI 1, R0",
        f"\tSTI R0, {v['count']}",
        f"\tLDI {v['inv']}, AR1",
        "\tADDI R0, AR1",
        "\tADDI R0, AR1",
        "\tLDI 0, R1",
        "\tCMPI 1, R0",
        "\tLDIEQ 1, R1",
        _page(first),
        f"\tSTI R1, @0x{first:06X}",
        "\tLDI *-AR1(2), R1",
        "\tLDI *-AR1(1), R2",
        _page(inv_hi),
        f"\tSTI R1, @0x{inv_hi:06X}",
        f"\tSTI R2, @0x{inv_lo:06X}",
        f"\tCALL {ent['isr']}",
        vpage,
        f"\tLDI {v['count']}, R0",
        f"\tCMPI {fw.win.n_window}, R0",
        "\tBNE leave",
        "\tLDI 1, R0",
        f"\tSTI R0, {v['flag']}",
        "leave",
        *[f"\t{op} {r}" for r in reversed(REGISTERS) for op in ("POPF", "POP")],
        "\tPOP DP", "\tPOP ST",
        "\tRETI",
        "tint0_end",
        "\t.data",
        f"k_stack\t.word 0x{stack:06X}",
        f"k_timer\t.word 0x{t0:06X}",
        f"k_host\t.word 0x{host:06X}",
        f"k_period\t.word {period}",
        f"k_go\t.word 0x{TIMER_GO:X}",
    ]
    return "\n".join(lines) + "\n"


@dataclass
class ImageRun:
    """What the image did over a recording: per window end (features, scores) as values;
    per sample period the sample ISR's cycles (entry included); the background's cycles per
    window end; TINT0s taken and missed; the host-link words."""

    windows: list[tuple[np.ndarray, np.ndarray]]
    isr_cycles: np.ndarray
    background_cycles: list[int]
    interrupts: int
    missed: int
    host: np.ndarray


def stage_inputs(fw, run, rec) -> np.ndarray:
    """The staging ring's words for ``rec`` (one stream): per sample the pulse flag, then the
    delta, y1 and y2 words as (hi, lo), as the c3x model's acquisition makes them."""
    y1, y2, pulse, timing = run.inputs([rec])
    x = fw._acquire_words(y1, y2, timing)
    n = len(y1)
    out = np.zeros((n, STAGE_WORDS), np.int64)
    out[:, 0] = np.asarray(pulse, np.int64).reshape(n)
    for j, name in enumerate(("delta", "y1", "y2")):
        w = np.asarray(x[name], np.int64).reshape(n)
        out[:, 1 + 2 * j] = (w >> 8) & M32
        out[:, 2 + 2 * j] = w & M32
    return out


def run_image(img: FirmwareImage, staged: np.ndarray, *, regions, state: dict) -> ImageRun:
    """Load the image (with ``state``: {program: {state name: words}} written into its state
    words, as the loader's initial data), stage the ring, reset, and run one timer-0 period at a
    time, each to half a period past its TINT0, for every staged sample; a window end still in
    the background after the last sample's half period is not sent (the windows are those the
    host link holds)."""
    from ..iss import Machine
    m = Machine(regions)
    words = dict(img.words)
    for j, w in enumerate(staged.ravel()):
        words[img.ring + j] = int(w) & M32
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
    n = len(staged)
    rows, bg_rows = m.profile_index(img.isr_code), m.profile_index(img.background_code)
    two_p = 2 * img.period
    isr, bg, last, bg_before = np.zeros(n, np.int64), [], 0, 0
    for k in range(n):          # TINT0 k at 2 P (k + 1) after the start: stop half a period on
        m.run(10**7, until=two_p * (k + 1) + two_p // 2)
        done = int(m.profile_rows[rows].sum())
        isr[k] = done - last + m.interrupt_entry
        last = done
        b = int(m.profile_rows[bg_rows].sum())
        if b - bg_before > 0:
            bg.append(b - bg_before)
        bg_before = b
    host = m.host_link()
    names = img.programs["window_end"][0].kernel.output_slots[0][0]
    per = 2 * len(names)
    windows = []
    for j in range(len(host) // per):
        w = host[j * per:(j + 1) * per].astype(np.int64)
        vals = [image(w[2 * i], w[2 * i + 1]) for i in range(len(names))]
        feats = np.array([vals[i] for i, nm in enumerate(names) if nm.startswith("f")])
        scores = np.array([vals[i] for i, nm in enumerate(names) if nm.startswith("score")])
        windows.append((feats, scores))
    return ImageRun(windows, isr, bg, m.interrupts().get("TINT0", 0), m.missed_events, host)

