"""The image's own code around the three programs: vectors, reset, the photo-switch ISR, the
sample ISR and the background loop (docs/asmgen.md "The interrupt-driven image").

* **reset**: stack, timer 1 started free-running (the photo switch's time base), then timer 0
  at the sample rate, INT0 and TINT0 enabled, the background loop.
* **INT0, the photo-switch ISR**: timer 1's counter into the latch word, the pulse flag set
  (ST, DP, AR0 saved).  INT0 is the highest-priority interrupt and the sample ISR lets it in
  (GIE set after saving ST), so a pulse is latched within a few cycles of its edge.
* **TINT0, the sample ISR**: ST, DP and the background's R0-R5 (40 bits: PUSH and PUSHF)
  saved; both ADC codes read on IOSTRB; the software timer-1 count of this sample's instant
  advanced by the period; the latch and its flag taken together (INT0 held off for four
  words): a pulse latched at or before this instant is this sample's, one latched after it
  (between the TINT0 and the read) waits for the next, as firmware_model/timer.py's row rule;
  ticks = count - latch; then the acquisition -- y = STF(FLOAT(code) * um_per_code), delta =
  STF(FLOAT(ticks) * tick_s) (firmware_model.adc.scale_codes, program.Firmware._acquire_words)
  -- into the program's input words.  During the settling time ``CALL isr_settling``; after it
  the rail counts (undecided.RAILS_MIX), the window count (1/n from a table walked by AR1, the
  first-sample flag), ``CALL isr``, the keyphasor's no-valid-angle flag ORed into the window's
  (program._LOST_FLAG); at a window's last sample the background's flag set.
* **background**: ``IDLE`` until a flag is set.  At the end of the settling time it copies the
  state words the settled ISR takes over; at a window end, with TINT0 masked (INT0 stays
  enabled), it takes the window's flags, rail counts and sample count and clears them, copies
  the window lanes into the window-end program's input words and clears the accumulating ones
  (the settled ISR program has no restart select: image.CLEARED), then ``CALL window_end``,
  the decision -- the first largest score (dsp.sonfin.class_index), the undecided rule
  (firmware_model.undecided), the alarm run (program.Firmware._decide) -- and the record to
  the host link (firmware_model.hostlink.encode_record's words).
"""

from __future__ import annotations

import re

from ..memmap import DEVICE_ADDRESSES, PERIPHERAL_REGISTERS
from ..undecided import CLIPPED, FLAT, KEYPHASOR, flat_features

__all__ = ["wrapper_source", "VARS", "WRAPPER_WORDS", "GIE", "SAVED"]

GIE = 0x2000                     # ST bit 13
INT0_IE, TINT0_IE = 0x1, 0x100   # IE bits 0 and 8
TIMER_GO = 0x2C0                 # CLKSRC | HLD_ | GO, pulse mode (tests/test_iss_interrupts.py)
SAVED = tuple(f"R{i}" for i in range(6))
"""The registers the background uses (its window-end program is generated with these only,
its copies and decision too), so the ones the sample ISR saves: R6 and R7 are the ISR's."""
VARS = ("count", "k", "flag", "inv", "pflag", "latch", "tick", "ticks", "noang", "rail1",
        "rail2", "per", "um", "tk", "rlo", "rhi")
"""The sample ISR's words, on chip beside its program's data: window count, sample count,
background flag, the 1/n table's base, the photo switch's flag and latch, the software
timer-1 count and the last ticks, the window's flags so far, the period, the scale constants
(single words, as the model's ``ar.const``) and the ADC rail codes."""
WRAPPER_WORDS = ("noang_w", "rail1_w", "rail2_w", "k_w", "windex", "runlen", "alarm", "flat")
"""The background's words (in the wrapper's data): the ended window's flags and last sample
count, the window index, the alarm run and latch, the flat threshold (a single word, as the
model's table constant)."""


class _Code:
    """Lines of assembly with DP kept: an operand written ``c.at(address)`` becomes
    ``@address``, with ``LDI page, DP`` emitted before its line when the address is on another
    page than the last one set (a name is a wrapper data word, on page 0)."""

    _OPERAND = re.compile(r"\x00([^\x00]+)\x00")

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.page: int | None = None

    @staticmethod
    def at(address: int | str) -> str:
        return f"\x00{address}\x00"

    def __call__(self, *lines: str) -> None:
        for line in lines:
            for operand in self._OPERAND.findall(line):
                page = 0 if not operand.isdigit() else int(operand) >> 16
                if page != self.page:
                    self.page = page
                    self.lines.append(f"\tLDI {page}, DP")
            self.lines.append("\t" + self._OPERAND.sub(
                lambda m: "@" + (f"0x{int(m[1]):06X}" if m[1].isdigit() else m[1]), line))

    def label(self, name: str) -> None:
        """A label: control may arrive with any DP."""
        self.lines.append(name)
        self.page = None


def wrapper_source(ctx) -> str:
    """The wrapper's source for build context ``ctx`` (image._Context: the firmware, the
    programs' slot addresses, the words' addresses)."""
    c = _Code()
    _vectors_and_reset(c, ctx)
    _background(c, ctx)
    _photo_isr(c, ctx)
    _sample_isr(c, ctx)
    c.lines += ["\t.data",
                f"k_stack\t.word 0x{ctx.stack:06X}",
                f"k_timer\t.word 0x{PERIPHERAL_REGISTERS['timer0_ctrl']:06X}",
                f"k_host\t.word 0x{DEVICE_ADDRESSES['hostlink_fifo']:06X}",
                f"k_period\t.word {ctx.period}",
                f"k_go\t.word 0x{TIMER_GO:X}",
                "k_free\t.word 0xFFFFFFFF",
                f"k_zhi\t.word 0x{ctx.zero[0]:08X}", f"k_zlo\t.word 0x{ctx.zero[1]:08X}"]
    c.lines += [f"{n}\t.word 0" for n in WRAPPER_WORDS[:-1]]
    c.lines.append(f"flat\t.word 0x{ctx.flat_word:08X}")
    return "\n".join(c.lines) + "\n"


def _vectors_and_reset(c: _Code, ctx) -> None:
    c.lines += ['\t.sect "vectors"', "\t.word reset", "\t.word int0", *["\t.word 0"] * 7,
                "\t.word tint0", "\t.text"]
    c.label("reset")
    c("LDI 0, DP")
    c.page = 0
    c("LDI @k_stack, SP", "LDI @k_timer, AR1", "LDI @k_host, AR2",
      "LDI @k_free, R0", "STI R0, *+AR1(24)",          # timer 1: period 2**32 - 1
      "LDI @k_period, R0", "STI R0, *+AR1(8)",
      f"LDI {INT0_IE | TINT0_IE}, IE",
      "LDI @k_go, R0", "STI R0, *+AR1(16)", "STI R0, *AR1")   # timer 1, then timer 0


def _background(c: _Code, ctx) -> None:
    c.label("background")
    c("IDLE")
    c(f"LDI {c.at(ctx.var['flag'])}, R0", "BZ background", f"ANDN {TINT0_IE}, IE",
      "CMPI 2, R0", "BEQ handover")
    v = ctx.var                                     # the window's flags, cleared for the next
    c(f"LDI {c.at(v['noang'])}, R0", f"LDI {c.at(v['rail1'])}, R1", f"LDI {c.at(v['rail2'])}, R2",
      f"LDI {c.at(v['k'])}, R3", "LDI 0, R4", f"STI R4, {c.at(v['noang'])}",
      f"STI R4, {c.at(v['rail1'])}", f"STI R4, {c.at(v['rail2'])}",
      f"STI R0, {c.at('noang_w')}", f"STI R1, {c.at('rail1_w')}",
      f"STI R2, {c.at('rail2_w')}", f"STI R3, {c.at('k_w')}")
    _copies(c, ctx.lane_copies)
    c(f"LDI {c.at('k_zhi')}, R0", f"LDI {c.at('k_zlo')}, R1")   # the accumulating lanes
    for address, word in ctx.clears:                # cleared for the next window's first
        c(f"STI {'R0' if word == ctx.zero[0] else 'R1'}, {c.at(address)}")
    c("LDI 0, R0", f"STI R0, {c.at(ctx.var['flag'])}", f"OR {TINT0_IE}, IE",
      f"CALL {ctx.entry['window_end']}")
    c.page = None
    _decide(c, ctx)
    c("BR background")
    c.label("handover")
    _copies(c, ctx.handover)
    c("LDI 0, R0", f"STI R0, {c.at(ctx.var['flag'])}", f"OR {TINT0_IE}, IE", "BR background")
    c.label("background_end")


def _copies(c: _Code, pairs) -> None:
    """Word copies ``(from, to words, hi)`` six at a time through R0-R5: the word to the last
    of ``to``, and with ``hi`` its ``>> 8`` to the first (a word input's hi, the image it has
    read as a register: docs/asmgen.md "Memory layout")."""
    for j in range(0, len(pairs), len(SAVED)):
        chunk = pairs[j:j + len(SAVED)]
        for r, (src, _, _) in enumerate(chunk):
            c(f"LDI {c.at(src)}, R{r}")
        for r, (_, dst, hi) in enumerate(chunk):
            c(f"STI R{r}, {c.at(dst[-1])}")
            if hi:
                c(f"LSH -8, R{r}", f"STI R{r}, {c.at(dst[0])}")


def _decide(c: _Code, ctx) -> None:
    """The window's decision and record (R0-R5 only): R2 the class word, R3 the reason, R1
    the alarm."""
    fw = ctx.fw
    scores = ctx.score_words
    c(f"LDF {c.at(scores[0])}, R0", "LDI 0, R2")
    for o, word in enumerate(scores[1:], start=1):            # dsp.sonfin.class_index
        c(f"LDF {c.at(word)}, R1", "CMPF R0, R1", "LDFGT R1, R0", f"LDIGT {o}, R2")
    c("LDI 0, R3")
    if fw.needs_angle:
        c(f"LDI {c.at('noang_w')}, R0", f"LDINZ {KEYPHASOR}, R3")
    if fw.adc is not None:
        for bit, name in zip(CLIPPED, ("rail1_w", "rail2_w")):
            c(f"LDI {c.at(name)}, R0", "LDI 0, R5", f"CMPI {fw.fdi.window // 2}, R0",
              f"LDIGT {bit}, R5", "OR R5, R3")
    flat = flat_features(fw.fdi)
    if flat is not None:
        for bit, i in zip(FLAT, flat):
            c("LDI 0, R5", f"LDF {c.at(ctx.feature_words[i])}, R0",
              f"LDF {c.at('flat')}, R1", "CMPF R1, R0", f"LDILT {bit}, R5", "OR R5, R3")
    c("NEGI R3, R4", "CMPI 0, R3", "LDINE R4, R2")             # undecided: minus the reason
    c(f"LDI {c.at('runlen')}, R5", "LDI R5, R4", "ADDI 1, R4", f"CMPI {fw.normal}, R2",
      "LDIEQ 0, R4", "CMPI 0, R3", "LDINE R5, R4", f"STI R4, {c.at('runlen')}",
      f"LDI {c.at('alarm')}, R1", f"CMPI {fw.fdi.alarm_latch}, R4", "LDIGE 1, R1",
      f"STI R1, {c.at('alarm')}")
    c(f"LDI {c.at('windex')}, R0", "STI R0, *AR2", "ADDI 1, R0",
      f"STI R0, {c.at('windex')}", f"LDI {c.at('k_w')}, R0", "SUBI 1, R0",
      "STI R0, *AR2", "STI R2, *AR2", "STI R1, *AR2")
    for word in (*scores, *(ctx.feature_words[int(i)] for i in fw.tables.selection.indices)):
        c(f"LDI {c.at(word)}, R0", "STI R0, *AR2")


def _photo_isr(c: _Code, ctx) -> None:
    c.label("int0")
    c("PUSH ST", "PUSH DP", "PUSH AR0")
    c(f"LDI {c.at(PERIPHERAL_REGISTERS['timer1_count'])}, AR0",
      f"STI AR0, {c.at(ctx.var['latch'])}", "LDI 1, AR0", f"STI AR0, {c.at(ctx.var['pflag'])}",
      "POP AR0", "POP DP", "POP ST", "RETI")
    c.label("int0_end")


def _acquire_into(c: _Code, ctx, name: str) -> None:
    """The sample's input words into program ``name``'s slots: the pulse (R2), and as memory
    words delta (R3), y1 (R6), y2 (R7) -- with the word's ``>> 8`` as its hi where the program
    reads that (docs/asmgen.md "Memory layout")."""
    slots = ctx.inputs[name]
    (pulse,) = slots["pulse"]
    c(f"STI R2, {c.at(pulse)}")
    for reg, inp in (("R3", "delta"), ("R6", "y1"), ("R7", "y2")):
        hi, lo = slots[inp]
        c(f"STF {reg}, {c.at(lo)}")
        if hi is not None:
            c(f"LDI {c.at(lo)}, R0", "LSH -8, R0", f"STI R0, {c.at(hi)}")


def _sample_isr(c: _Code, ctx) -> None:
    fw, v = ctx.fw, ctx.var
    n = fw.win.n_window
    c.label("tint0")
    c("PUSH ST", f"OR {GIE}, ST", "PUSH DP")        # the photo switch may interrupt from here
    c(*[f"{op} {r}" for r in SAVED for op in ("PUSH", "PUSHF")])
    c(f"LDI {c.at(DEVICE_ADDRESSES['adc_y1'])}, R4",
      f"LDI {c.at(DEVICE_ADDRESSES['adc_y2'])}, R5")
    c(f"LDI {c.at(v['tick'])}, R1", f"ADDI {c.at(v['per'])}, R1", f"STI R1, {c.at(v['tick'])}",
      f"ANDN {GIE}, ST",                             # the latch and its flag together
      f"LDI {c.at(v['pflag'])}, R2", f"LDI {c.at(v['latch'])}, R3",
      "SUBI3 R3, R1, R3", "LDILT 0, R2",            # latched after this instant: next sample's
      f"LDI {c.at(v['pflag'])}, R0", "SUBI R2, R0", f"STI R0, {c.at(v['pflag'])}",
      f"OR {GIE}, ST",
      "CMPI 0, R2", "LDIEQ 0, R3", f"STI R3, {c.at(v['ticks'])}",
      "FLOAT R3, R3", f"MPYF {c.at(v['tk'])}, R3",
      f"LDI {c.at(v['k'])}, R0", "ADDI 1, R0", f"STI R0, {c.at(v['k'])}",
      f"CMPI {fw.settle}, R0", "BGTD settled",
      "FLOAT R4, R6", f"MPYF {c.at(v['um'])}, R6", "FLOAT R5, R7",     # the delay slots
      f"MPYF {c.at(v['um'])}, R7")
    _acquire_into(c, ctx, "isr_settling")
    c(f"CALL {ctx.entry['isr_settling']}")
    c.page = None
    pops = [f"{op} {r}" for r in reversed(SAVED) for op in ("POPF", "POP")]
    c(f"LDI {c.at(v['k'])}, R0", f"CMPI {fw.settle}, R0", "BNE leave", "LDI 2, R0",
      f"STI R0, {c.at(v['flag'])}")
    c.label("leave")
    c(*pops[:3], "BR popped")
    c.label("settled")
    c.page = v["k"] >> 16
    c(f"MPYF {c.at(v['um'])}, R7")
    for reg, rail in (("R4", "rail1"), ("R5", "rail2")):        # undecided.RAILS_MIX
        c("LDI 0, R0", f"CMPI {c.at(v['rlo'])}, {reg}", "LDIEQ 1, R0",
          f"CMPI {c.at(v['rhi'])}, {reg}", "LDIEQ 1, R0", f"ADDI {c.at(v[rail])}, R0",
          f"STI R0, {c.at(v[rail])}")
    _acquire_into(c, ctx, "isr")
    first, (inv_hi, inv_lo) = ctx.inputs["isr"]["first"][0], ctx.inputs["isr"]["inv_n"]
    c(f"LDI {c.at(v['count'])}, R0", f"CMPI {n}, R0", "LDIEQ 0, R0", "ADDI 1, R0",
      f"STI R0, {c.at(v['count'])}", "LDI 0, R1", "CMPI 1, R0", "LDIEQ 1, R1",
      f"LDIEQ {c.at(v['inv'])}, AR1",              # AR1 walks the 1/n table (kept between ISRs)
      f"STI R1, {c.at(first)}", "LDI *AR1++, R1", "LDI *AR1++, R2",
      f"STI R1, {c.at(inv_hi)}", f"STI R2, {c.at(inv_lo)}", f"CALL {ctx.entry['isr']}")
    c.page = None
    c(f"LDI {c.at(ctx.outputs['valid'])}, R0", "XOR 1, R0",        # program._LOST_FLAG
      f"OR {c.at(ctx.outputs['lost'])}, R0", f"OR {c.at(v['noang'])}, R0",
      f"STI R0, {c.at(v['noang'])}", f"LDI {c.at(v['count'])}, R1", f"CMPI {n}, R1",
      "BNED popped", *pops[:3],                     # the delay slots: the first restores
      "LDI 1, R5", f"STI R5, {c.at(v['flag'])}")  # the window's last sample
    c.label("popped")
    c(*pops[3:], "POP DP", "POP ST", "RETI")
    c.label("tint0_end")
