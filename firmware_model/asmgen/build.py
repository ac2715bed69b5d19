"""The firmware's three programs for one tables image, placed, assembled and checked: the
settling and the settled sample ISR (``isr_settling``, ``isr``) and the window ends
(``window_end``), each generated from its traced tape (firmware_model.isr_tapes) and assembled
at its own place in the external SRAM (docs/asmgen.md "Building the firmware image").

Placement: from 0x000100 in STRB0, each program's code then its data, every section starting
on a 256-word boundary, one after another; a data section never crosses a 64K-word page (DP
holds one: the next page is taken instead).  One program whose data fits in RAM0 and RAM1
(512 words) may have them on chip, as the ISS runner does: the settled ISR first (it runs
every sample), then the settling ISR, then the window ends.

The programs' labels collide (``start``, ``D``, ``T<k>``, ``S<k>``): each is assembled alone.
Every code word is disassembled and the text assembled again at its address: a word that does
not come back (or prints as ``.word``) raises :class:`RoundTripError`.
"""

from __future__ import annotations

import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from ..asm import Program, assemble_statement, disassembler
from ..asm.errors import AsmError
from ..memmap import DATA_SRAM, ONCHIP, Region, UnmappedAddress, region_of
from .generate import AsmKernel

__all__ = ["PROGRAMS", "TEXT", "ONCHIP_DATA", "FirmwareBuild", "BuiltProgram", "RoundTripError",
           "KernelSection", "build", "place", "spans", "check_round_trip",
           "firmware_for"]

PROGRAMS = ("isr_settling", "isr", "window_end")
TEXT = 0x000100                 # the first program's code
ONCHIP_DATA = 0x87FE00          # RAM0, RAM1 after it: 512 words
ONCHIP_WORDS = 512
ONCHIP_PRIORITY = ("isr", "isr_settling", "window_end")
STACK_WORDS = 48                # the image's stack: the sample ISR's 18 saved words over the
#                                 background's CALL (firmware_model.asmgen.image) need 20
PAGE = 0x100                    # section alignment
DP_PAGE = 0x10000               # the words one DP value reaches


class RoundTripError(ValueError):
    """A code word that does not disassemble and assemble back to itself."""


@dataclass(frozen=True)
class KernelSection:
    """The code of one kernel (``ar.section`` of the trace) in a program: ``label`` (S<k>),
    first and last address.  ``(start)`` is the program's LDP before the first kernel,
    ``(none)`` code before the trace's first section mark."""

    kernel: str
    label: str
    first: int
    last: int

    @property
    def words(self) -> int:
        return self.last - self.first + 1


@dataclass(frozen=True)
class BuiltProgram:
    """One program: its generated source, the assembled Program, where its sections are."""

    name: str
    asm: AsmKernel
    program: Program
    text_base: int
    data_base: int
    sections: tuple[KernelSection, ...]

    @property
    def source(self) -> str:
        return self.asm.source

    @property
    def code_words(self) -> int:
        return self.asm.code_words

    @property
    def data_words(self) -> int:
        return self.asm.data_words

    @property
    def text_range(self) -> tuple[int, int]:
        return self.text_base, self.text_base + self.code_words - 1

    @property
    def data_range(self) -> tuple[int, int]:
        return self.data_base, self.data_base + self.data_words - 1

    def asm_text(self) -> str:
        """The source with a header naming the bases it is assembled at."""
        return (f"; {self.name}: rotorfdi firmware build (firmware_model.asmgen.build)\n"
                f"; assemble with .text at 0x{self.text_base:06X}, .data at "
                f"0x{self.data_base:06X}\n{self.source}")


def place(sizes: dict[str, tuple[int, int]], *, onchip: bool = True,
          start: int = TEXT, room: int = ONCHIP_WORDS) -> dict[str, tuple[int, int]]:
    """{name: (text base, data base)} for {name: (code words, data words)} in order, the
    first code at ``start``: see the module notes; ``room``: the on-chip words a program's
    data may take (the rest kept for other words)."""
    chip = next((n for n in ONCHIP_PRIORITY if n in sizes and sizes[n][1] <= room),
                None) if onchip else None
    out, at = {}, start
    for name, (code, data) in sizes.items():
        text, at = at, _align(at + code)
        if name == chip:
            base = ONCHIP_DATA
        else:
            base = at
            if base // DP_PAGE != (base + max(data, 1) - 1) // DP_PAGE:
                base = _align(base, DP_PAGE)
            if data > DP_PAGE:
                raise ValueError(f"{name}: {data} data words do not fit one 64K-word page")
            at = _align(base + data)
        out[name] = (text, base)
    return out


def spans(first: int, last: int, regions) -> dict[str, int]:
    """{region: words} of the addresses ``first``..``last``: all in one region, or in RAM0
    and RAM1 (one block of 512 words); ValueError otherwise."""
    try:
        a, b = region_of(first, regions), region_of(last, regions)
    except UnmappedAddress as exc:
        raise ValueError(f"0x{first:06X}-0x{last:06X}: {exc}") from None
    if a == b:
        return {a.name: last - first + 1}
    if (a.name, b.name) == ONCHIP:
        return {a.name: a.end - first + 1, b.name: last - b.start + 1}
    raise ValueError(f"0x{first:06X}-0x{last:06X} leaves its region {a.name}")


def _align(address: int, to: int = PAGE) -> int:
    return (address + to - 1) // to * to


class FirmwareBuild:
    """The firmware image of one tables image: :attr:`programs` {name: BuiltProgram}, the
    :attr:`wrapper` (vectors, reset, sample ISR, background loop: a Program), :meth:`image`
    (every word: programs, wrapper, the 1/n table, the wrapper's words), :meth:`memory_report`,
    :meth:`write`."""

    def __init__(self, programs: dict[str, BuiltProgram], img, regions: tuple[Region, ...],
                 *, wait_states: int = 0, label: str = "", sram_words: int = 32768) -> None:
        self.programs, self.regions, self.img = programs, regions, img
        self.wrapper: Program = img.wrapper
        self.wait_states, self.label, self.sram_words = wait_states, label, sram_words

    def image(self) -> dict[int, int]:
        """{address: word} of the whole image, address-sorted."""
        return dict(sorted(self.img.words.items()))

    def hex_text(self) -> str:
        """``AAAAAA WWWWWWWW`` per word, address-sorted."""
        return "".join(f"{a:06X} {w:08X}\n" for a, w in self.image().items())

    def region(self, address: int) -> Region:
        return region_of(address, self.regions)

    def memory_report(self) -> str:
        """Per program its words, regions and ranges; the totals per region against the
        region's size (firmware_model.memmap); per kernel section its code words."""
        rows = [f"firmware build{' of ' + self.label if self.label else ''}: "
                f"{len(self.programs)} programs and the wrapper, STRB0 wait states "
                f"{self.wait_states}",
                "",
                f"{'program':<13} {'code':>6} {'data':>6}  code at               data at"]
        used: dict[str, int] = {}
        for p in self.programs.values():
            where = []
            for a, b in (p.text_range, p.data_range):
                inside = spans(a, b, self.regions)
                for r, n in inside.items():
                    used[r] = used.get(r, 0) + n
                where.append(f"{'+'.join(inside):<6} {a:06X}-{b:06X}")
            rows.append(f"{p.name:<13} {p.code_words:>6} {p.data_words:>6}  "
                        f"{where[0]:<21} {where[1]}")
        img, wrap = self.img, self.wrapper
        code, data = (sorted(wrap.sections.get(k, {})) for k in (".text", ".data"))
        n_inv = 2 * img.window
        vectors = sorted(wrap.sections.get("vectors", {}))
        extra = [("vectors", 0, len(vectors), None, (vectors[0], vectors[-1])),
                 ("wrapper", len(code), len(data), (code[0], code[-1]), (data[0], data[-1])),
                 ("1/n table", 0, n_inv, None, (img.inv_table, img.inv_table + n_inv - 1)),
                 ("vars, stack", 0, len(img.vars) + STACK_WORDS, None,
                  (min(img.vars.values()), img.stack + STACK_WORDS - 1))]
        for name, n_code, n_data, text, where in extra:
            cells = []
            for span in (text, where):
                if span is None:
                    cells.append("-")
                    continue
                inside = spans(*span, self.regions)
                for r, n in inside.items():
                    used[r] = used.get(r, 0) + n
                cells.append(f"{'+'.join(inside):<6} {span[0]:06X}-{span[1]:06X}")
            rows.append(f"{name:<13} {n_code:>6} {n_data:>6}  {cells[0]:<21} {cells[1]}")
        total_code = sum(p.code_words for p in self.programs.values()) + len(code)
        total_data = sum(p.data_words for p in self.programs.values()) + \
            sum(n for _, _, n, _, _ in extra)
        rows.append(f"{'total':<13} {total_code:>6} {total_data:>6}  "
                    f"{total_code + total_data} words")
        rows += ["", f"{'region':<8} {'used':>8} {'size':>10}"]
        by_name = {r.name: r for r in self.regions}
        for name in (DATA_SRAM, *ONCHIP):
            n, size = used.get(name, 0), by_name[name].words
            rows.append(f"{name:<8} {n:>8} {size:>10}  {100 * n / size:5.2f} %")
        last = max(a for a in self.image() if region_of(a, self.regions).name == DATA_SRAM)
        rows.append(f"highest SRAM address 0x{last:06X}; populated SRAM (TargetConfig.sram_words) "
                    f"000000-{self.sram_words - 1:06X}, {self.sram_words} words: "
                    + ("the image fits" if last < self.sram_words else
                       f"the image ends {last + 1 - self.sram_words} words past it"))
        rows += ["", "kernel sections (code words):"]
        for p in self.programs.values():
            words: dict[str, int] = {}
            for s in p.sections:
                words[s.kernel] = words.get(s.kernel, 0) + s.words
            rows.append(f"  {p.name:<13} " + ", ".join(f"{k} {n}" for k, n in words.items()))
        return "\n".join(rows) + "\n"

    def files(self) -> dict[str, str]:
        """{file name: text} of what :meth:`write` writes."""
        out = {}
        for p in self.programs.values():
            out[f"{p.name}.asm"] = p.asm_text()
            out[f"{p.name}.lst"] = p.program.listing_text()
            out[f"{p.name}.map"] = p.program.map_text()
        out["wrapper.asm"] = self.wrapper_asm_text()
        out["wrapper.lst"] = self.wrapper.listing_text()
        out["wrapper.map"] = self.wrapper.map_text()
        out["firmware.hex"] = self.hex_text()
        out["memory.txt"] = self.memory_report()
        return out

    def wrapper_asm_text(self) -> str:
        """The wrapper's source with a header naming its bases."""
        wrap = self.wrapper
        text, data = min(wrap.sections[".text"]), min(wrap.sections[".data"])
        return (f"; wrapper: rotorfdi firmware build (firmware_model.asmgen.image)\n"
                f"; assemble with .text at 0x{text:06X}, .data at 0x{data:06X}, "
                f'"vectors" at 0x000000\n{self.img.wrapper_source}')

    def write(self, out_dir: str | Path) -> list[Path]:
        """Every file into ``out_dir`` (made if missing), each written whole or not at all;
        the paths written."""
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        return [_write_atomic(folder / name, text.encode("utf-8"))
                for name, text in self.files().items()]


def _write_atomic(path: Path, data: bytes) -> Path:
    """``path`` whole or not at all: a temporary file in the same folder, flushed, renamed over
    it (host.atomic_write's pattern; firmware_model does not import host)."""
    tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def check_round_trip(name: str, program: Program) -> int:
    """Every code word of ``program`` disassembled and assembled again at its address; the
    words checked.  RoundTripError names the first that does not come back."""
    words = program.sections.get(".text", {})
    for address, word in sorted(words.items()):
        text = disassembler.disassemble(word, address)
        try:
            again = None if text.startswith(".word") else assemble_statement(text, address)
        except AsmError as exc:
            raise RoundTripError(f"{name}: 0x{address:06X} {word:08X} disassembles to "
                                 f"{text!r}, which does not assemble: {exc}") from None
        if again != word:
            got = "no instruction" if again is None else f"{again:08X}"
            raise RoundTripError(f"{name}: 0x{address:06X} {word:08X} disassembles to "
                                 f"{text!r}, which assembles to {got}")
    return len(words)


def firmware_for(tables, wait_states: int = 0):
    """(a :class:`firmware_model.program.Firmware` of ``tables`` for one stream, the card's
    memory map, timer 0's setup), as a run on a C32-60 at the tables' rate makes them."""
    from ..target import Target, TargetConfig, TargetRun
    target = Target(TargetConfig(fmt="c3x", wait_states=wait_states))
    status = target.boot(tables)
    if not status.loaded:
        raise ValueError(status.reason)
    run = TargetRun(target, tables.config, [], (), None, None)
    return run.firmware(1), target.regions, run.timer


def _sections(asm: AsmKernel, prog: Program, text: int) -> tuple[KernelSection, ...]:
    """The kernel sections of a program assembled with its code at ``text``."""
    starts = [prog.symbols[mark] for mark, _ in asm.sections]
    ends = starts[1:] + [text + asm.code_words]
    sections = [KernelSection(kernel or "(none)", mark, a, b - 1)
                for (mark, kernel), a, b in zip(asm.sections, starts, ends) if b > a]
    if starts[0] > text:                        # LDP D before the first kernel's code
        sections.insert(0, KernelSection("(start)", "start", text, starts[0] - 1))
    return tuple(sections)


def build(tables, *, wait_states: int = 0, onchip: bool = True,
          label: str | None = None) -> FirmwareBuild:
    """The firmware image for ``tables`` (a c3x :class:`NetworkTables`): the three programs
    and the wrapper of :func:`firmware_model.asmgen.image.build_image` (vectors, reset, the
    sample ISR, the background loop) for a C32-60 at the tables' rate and the default
    settling time, placed, assembled and round-trip checked (module notes).  ``wait_states``:
    STRB0's, for the map the report names (the code does not depend on them); ``onchip`` False
    keeps every program's data in the SRAM; ``label`` names the tables in the report."""
    if tables.number_format != "c3x":
        raise ValueError(f"{tables.number_format} tables: the firmware build generates c3x "
                         "code only")
    from .image import build_image
    fw, regions, timer = firmware_for(tables, wait_states)
    img = build_image(fw, period=timer.period, onchip=onchip)
    programs = {}
    for name in PROGRAMS:
        asm, prog = img.programs[name]
        text, data = min(prog.sections[".text"]), prog.symbols["D"]
        if sorted(prog.sections[".text"]) != list(range(text, text + asm.code_words)):
            raise ValueError(f"{name}: the code is not {asm.code_words} words from 0x{text:06X}")
        programs[name] = BuiltProgram(name, asm, prog, text, data,
                                      _sections(asm, prog, text))
    for p in programs.values():
        for a, b in (p.text_range, p.data_range):
            spans(a, b, regions)                # in one region (or RAM0 and RAM1), or raise
        check_round_trip(p.name, p.program)
    check_round_trip("wrapper", img.wrapper)
    from ..target import TargetConfig
    label = f"{label or 'tables'} ({tables.config.model.upper()}, {tables.number_format})"
    return FirmwareBuild(programs, img, regions, wait_states=wait_states, label=label,
                         sram_words=TargetConfig().sram_words)
