"""Two-pass assembler for TI-syntax TMS320C3x source (see docs/assembler.md).

Pass 1 reads the lines, joins ``||`` pairs, classifies operands, chooses each instruction's
format (:func:`isa.plan`) and gives every statement its address; pass 2 evaluates the
expressions and packs the words.  Sections are placed at base addresses the caller gives.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from dsp.formats import c3x

from .errors import AsmError
from .expr import Expr, parse_expr
from .isa import FLOW_CONTROL, Insn, Plan, plan
from .operands import parse_operand

__all__ = ["Program", "ListingLine", "assemble", "assemble_file", "assemble_statement"]

_LABEL = re.compile(r"^([A-Za-z_.$][\w.$]*):?")
_SYMBOL = re.compile(r"^[A-Za-z_.$][\w.$]*$")
DELAY_SLOTS = 3


@dataclass(frozen=True)
class ListingLine:
    """One listing row: address and word (None for a line without a word), source line."""

    line: int
    address: int | None
    word: int | None
    text: str


@dataclass
class Program:
    """The assembler's output: words per section, symbols, listing."""

    sections: dict[str, dict[int, int]] = field(default_factory=dict)
    symbols: dict[str, int | float] = field(default_factory=dict)
    globals: set[str] = field(default_factory=set)
    listing: list[ListingLine] = field(default_factory=list)

    def image(self) -> dict[int, int]:
        """All sections' words in one address -> word map."""
        out: dict[int, int] = {}
        for words in self.sections.values():
            out.update(words)
        return out

    def map_text(self) -> str:
        """The symbol map as text, by value: value, ``g`` for a .global, name."""
        rows = []
        for name, value in sorted(self.symbols.items(), key=lambda kv: (kv[1], kv[0])):
            shown = f"{value:06X}" if isinstance(value, int) else repr(value)
            rows.append(f"{shown:>8}  {'g' if name in self.globals else ' '}  {name}")
        return "\n".join(rows) + "\n"

    def listing_text(self) -> str:
        """The listing as text: line, address, word, source."""
        rows = []
        for row in self.listing:
            addr = f"{row.address:06X}" if row.address is not None else " " * 6
            word = f"{row.word:08X}" if row.word is not None else " " * 8
            rows.append(f"{row.line:5d}  {addr}  {word}  {row.text}")
        return "\n".join(rows) + "\n"


@dataclass
class _Statement:
    line: int
    section: str
    address: int
    kind: str                     # "insn", "word", "float"
    plan: Plan | None = None
    expr: Expr | None = None
    word: int | None = None


def _split_operands(text: str) -> list[str]:
    """Operands separated by commas outside parentheses and quotes."""
    out, depth, cur, quote = [], 0, "", False
    for ch in text:
        if ch == '"':
            quote = not quote
        if ch == "," and depth == 0 and not quote:
            out.append(cur)
            cur = ""
            continue
        depth += (ch == "(") - (ch == ")")
        cur += ch
    if cur.strip() or out:
        out.append(cur)
    return [o.strip() for o in out]


def _strip_comment(line: str) -> str:
    quote = False
    for i, ch in enumerate(line):
        if ch == '"':
            quote = not quote
        elif ch == ";" and not quote:
            return line[:i]
    return line


def _parse_insn(body: str) -> Insn:
    parts = body.split(None, 1)
    ops = _split_operands(parts[1]) if len(parts) > 1 else []
    if any(not o for o in ops):
        raise AsmError(f"empty operand in {body.strip()!r}")
    return Insn(parts[0].upper(), tuple(parse_operand(o) for o in ops))


class _Evaluator:
    def __init__(self, symbols):
        self.symbols = symbols

    def int(self, expr: Expr) -> int:
        return expr.value(self.symbols, integer=True)

    def float(self, expr: Expr) -> float:
        return float(expr.value(self.symbols, integer=False))


class _Assembler:
    def __init__(self, path: str, bases: dict[str, int]):
        self.path, self.bases = path, dict(bases)
        self.counters: dict[str, int] = {}
        self.section = ".text"
        self.symbols: dict[str, int | float] = {}
        self.globals: dict[str, int] = {}
        self.statements: list[_Statement] = []
        self.listing: list[tuple[int, str, int | None, int]] = []   # line, text, first, n
        self.slots: dict[str, tuple[int, int]] = {}   # section -> (slots left, branch line)

    def err(self, message: str, line: int) -> AsmError:
        return AsmError(message, path=self.path, line=line)

    def here(self, section: str | None = None, line: int = 0) -> int:
        section = section or self.section
        if section not in self.counters:
            if section not in self.bases:
                raise self.err(f"no base address given for section {section!r}", line)
            self.counters[section] = self.bases[section]
        return self.counters[section]

    def define(self, name: str, value, line: int) -> None:
        if name in self.symbols:
            raise self.err(f"duplicate symbol {name!r}", line)
        self.symbols[name] = value

    # ---------------------------------------------------------------- pass 1
    def pass1(self, lines: list[str]) -> None:
        joined: list[tuple[int, str, str]] = []          # (line, label part, body)
        for num, raw in enumerate(lines, 1):
            text = _strip_comment(raw).rstrip()
            if text.lstrip().startswith("||"):
                if not joined or not joined[-1][2].strip():
                    raise self.err("'||' without an instruction before it", num)
                first_line, label, body = joined[-1]
                joined[-1] = (first_line, label, body + " || " + text.lstrip()[2:])
                self.listing.append((num, raw.rstrip(), None, 0))
                continue
            label, body = "", text
            if text and not text[0].isspace():
                m = _LABEL.match(text)
                if not m:
                    raise self.err(f"bad label {text.split()[0]!r}", num)
                label, body = m.group(1), text[m.end():]
            joined.append((num, label, body))
            self.listing.append((num, raw.rstrip(), None, 0))
        listing_at = {row[0]: i for i, row in enumerate(self.listing)}
        for num, label, body in joined:
            try:
                stmt_index = len(self.statements)
                self.statement(num, label, body.strip())
                if len(self.statements) > stmt_index:
                    i = listing_at[num]
                    self.listing[i] = (num, self.listing[i][1], stmt_index,
                                       len(self.statements) - stmt_index)
            except AsmError as e:
                raise e.at(self.path, num) from None
        for name, line in self.globals.items():
            if name not in self.symbols:
                raise self.err(f"undefined symbol {name!r} (declared .global; no linker)", line)

    def statement(self, num: int, label: str, body: str) -> None:
        word = body.split(None, 1)
        head = word[0].lower() if word else ""
        rest = word[1] if len(word) > 1 else ""
        if head == ".usect":
            self.usect(num, label, rest)
            return
        if head == ".set":
            if not label:
                raise AsmError(".set needs a symbol in column 1")
            self.define(label, parse_expr(rest).value(self.symbols, integer=False), num)
            return
        if head in (".text", ".data", ".sect"):
            if head == ".sect":
                name = rest.strip().strip('"')
                if not name:
                    raise AsmError('.sect needs a section name: .sect "name"')
            else:
                name = head
            self.section = name
            self.here(name, num)
        if label:
            self.define(label, self.here(line=num), num)
        if not body or head in (".text", ".data", ".sect"):
            return
        if head.startswith("."):
            self.directive(num, head, rest)
            return
        self.instruction(num, body)

    def directive(self, num: int, head: str, rest: str) -> None:
        args = _split_operands(rest)
        if head == ".global":
            for name in args:
                if not _SYMBOL.match(name):
                    raise AsmError(f"bad symbol name {name!r}")
                self.globals.setdefault(name, num)
        elif head in (".word", ".float"):
            if not args:
                raise AsmError(f"{head} needs at least one value")
            for arg in args:
                self.emit_data(num, head[1:], parse_expr(arg))
        elif head == ".space":
            n = self.count(args, head)
            for _ in range(n):
                self.emit_data(num, "word", parse_expr("0"))
        elif head == ".align":
            n = self.count(args, head)
            if n & (n - 1):
                raise AsmError(".align takes a power of two")
            while self.here() % n:
                self.emit_data(num, "word", parse_expr("0"))
        elif head == ".bss":
            self.reserve(num, args)
        else:
            raise AsmError(f"unknown directive {head}")

    def count(self, args: list[str], head: str) -> int:
        if len(args) != 1:
            raise AsmError(f"{head} takes one count")
        n = parse_expr(args[0]).value(self.symbols)
        if n < 1:
            raise AsmError(f"{head} count must be positive, got {n}")
        return n

    def reserve(self, num: int, args: list[str]) -> None:
        """``.bss sym, size``: uninitialized words in section .bss."""
        if len(args) != 2:
            raise AsmError(".bss takes a symbol and a size")
        name, size, section = args[0], args[1], ".bss"
        if not _SYMBOL.match(name):
            raise AsmError(f"bad symbol name {name!r}")
        n = parse_expr(size).value(self.symbols)
        self.define(name, self.here(section, num), num)
        self.counters[section] += n

    def usect(self, num: int, label: str, rest: str) -> None:
        """``sym .usect "section", size``: uninitialized words in a named section."""
        args = _split_operands(rest)
        if not label or len(args) != 2:
            raise AsmError('.usect is written  sym .usect "section", size')
        section = args[0].strip('"')
        n = parse_expr(args[1]).value(self.symbols)
        self.define(label, self.here(section, num), num)
        self.counters[section] += n

    def emit_data(self, num: int, kind: str, expr: Expr) -> None:
        self.delay_slot(num, None)
        self.statements.append(_Statement(num, self.section, self.here(line=num), kind,
                                          expr=expr))
        self.counters[self.section] += 1

    def instruction(self, num: int, body: str) -> None:
        halves = body.split("||")
        if len(halves) > 2:
            raise AsmError("a parallel instruction has two halves")
        insns = tuple(_parse_insn(h) for h in halves)
        p = plan(insns)
        self.delay_slot(num, p.control)
        self.statements.append(_Statement(num, self.section, self.here(line=num), "insn",
                                          plan=p))
        self.counters[self.section] += 1

    def delay_slot(self, num: int, control: str | None) -> None:
        """SPRU031 §7.2: the three words after a delayed branch may not change the flow."""
        left = self.slots.get(self.section)
        if left and left[0] > 0:
            if control in FLOW_CONTROL:
                raise AsmError(f"{control} instruction in the delay slot of the delayed branch "
                               f"on line {left[1]}")
            self.slots[self.section] = (left[0] - 1, left[1])
        if control == "delayed":
            self.slots[self.section] = (DELAY_SLOTS, num)

    # ---------------------------------------------------------------- pass 2
    def pass2(self) -> Program:
        ev = _Evaluator(self.symbols)
        prog = Program(symbols=dict(self.symbols), globals=set(self.globals))
        for s in self.statements:
            try:
                if s.kind == "insn":
                    word = s.plan.emit(s.address, ev)
                elif s.kind == "float":
                    word = int(c3x.encode(ev.float(s.expr), mode="rnd"))
                else:
                    v = ev.int(s.expr)
                    if not -0x80000000 <= v <= 0xFFFFFFFF:
                        raise AsmError(f".word value {v} does not fit 32 bits")
                    word = v & 0xFFFFFFFF
            except AsmError as e:
                raise e.at(self.path, s.line) from None
            s.word = word
            prog.sections.setdefault(s.section, {})[s.address] = word
        for num, text, first, n in self.listing:
            if first is None:
                prog.listing.append(ListingLine(num, None, None, text))
                continue
            for k, s in enumerate(self.statements[first:first + n]):
                prog.listing.append(ListingLine(num, s.address, s.word, text if k == 0 else ""))
        return prog


def assemble(source: str, bases: dict[str, int] | None = None, *,
             path: str = "<source>") -> Program:
    """Assemble TI-syntax source text; ``bases``: section name -> first address.

    Sections without a base raise AsmError when used; the default places ``.text`` at 0.
    """
    asm = _Assembler(path, bases if bases is not None else {".text": 0})
    asm.pass1(source.splitlines())
    return asm.pass2()


def assemble_file(path: str | Path, bases: dict[str, int] | None = None) -> Program:
    """Assemble a source file; diagnostics name it."""
    p = Path(path)
    return assemble(p.read_text(), bases, path=str(p))


def assemble_statement(text: str, address: int = 0,
                       symbols: dict[str, int | float] | None = None) -> int:
    """The word of one instruction (``a || b`` for a pair) at ``address``."""
    asm = _Assembler("<statement>", {".text": address})
    asm.symbols.update(symbols or {})
    asm.pass1([" " + text])
    words = asm.pass2().sections.get(".text", {})
    if len(words) != 1:
        raise AsmError(f"not one instruction: {text!r}")
    return words[address]
