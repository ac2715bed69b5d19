"""Operand syntax (TI form): registers, ``@direct``, ``*indirect`` and immediates (SPRU031 ch. 6).

Parsing gives an operand's kind, which decides the instruction format in pass 1; the values
inside (expressions) are evaluated in pass 2.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .encoding import (
    INDIRECT_BITREV,
    INDIRECT_IR0,
    INDIRECT_IR1,
    INDIRECT_PLAIN,
    REGISTERS,
)
from .errors import AsmError
from .expr import Expr, parse_expr

__all__ = ["Reg", "Direct", "Indirect", "Immediate", "Operand", "parse_operand",
           "indirect_text"]


@dataclass(frozen=True)
class Reg:
    """A register operand (number as the 5-bit fields hold it)."""

    num: int


@dataclass(frozen=True)
class Direct:
    """``@expr``: a 24-bit address whose low 16 bits the word holds (EA = DP<<16 | low 16)."""

    expr: Expr


@dataclass(frozen=True)
class Indirect:
    """``*...ARn...``: mode code (SPRU031 §6.3), auxiliary register, displacement.

    ``disp`` is None where the syntax gives none: implied 1 for modes 0-7, no field otherwise.
    """

    mod: int
    ar: int
    disp: Expr | None


@dataclass(frozen=True)
class Immediate:
    """A constant or a branch target, as an expression."""

    expr: Expr


Operand = Reg | Direct | Indirect | Immediate

_INDIRECT = re.compile(
    r"^\*\s*(?P<pre>\+\+|--|\+|-)?\s*AR(?P<ar>[0-7])\s*(?P<post>\+\+|--)?"
    r"\s*(?:\((?P<disp>[^)]*)\))?\s*(?P<suffix>%|B)?$", re.IGNORECASE)
_PRE = {"+": 0, "-": 1, "++": 2, "--": 3}
_POST = {"++": 4, "--": 5}


def parse_operand(text: str) -> Operand:
    """Classify one operand's text; raise AsmError for a malformed one."""
    t = text.strip()
    if not t:
        raise AsmError("empty operand")
    if t.upper() in REGISTERS:
        return Reg(REGISTERS[t.upper()])
    if t.startswith("@"):
        return Direct(parse_expr(t[1:]))
    if t.startswith("*"):
        return _parse_indirect(t)
    return Immediate(parse_expr(t))


def _parse_indirect(t: str) -> Indirect:
    m = _INDIRECT.match(t)
    if not m:
        raise AsmError(f"bad indirect operand {t!r}")
    pre, post, disp, suffix = m["pre"], m["post"], m["disp"], (m["suffix"] or "").upper()
    ar = int(m["ar"])
    if pre and post:
        raise AsmError(f"bad indirect operand {t!r}: both pre- and post-modification")
    if suffix == "B":
        if post != "++" or (disp or "").strip().upper() != "IR0":
            raise AsmError(f"bad indirect operand {t!r}: bit-reversed is *ARn++(IR0)B only")
        return Indirect(INDIRECT_BITREV, ar, None)
    if not pre and not post:
        if disp is not None or suffix:
            raise AsmError(f"bad indirect operand {t!r}: a displacement needs + - ++ or --")
        return Indirect(INDIRECT_PLAIN, ar, None)
    if suffix == "%" and not post:
        raise AsmError(f"bad indirect operand {t!r}: circular (%) is post-modify only")
    mod = _PRE[pre] if pre else _POST[post] + (2 if suffix == "%" else 0)
    index = (disp or "").strip().upper()
    if index == "IR0":
        return Indirect(mod + INDIRECT_IR0, ar, None)
    if index == "IR1":
        return Indirect(mod + INDIRECT_IR1, ar, None)
    return Indirect(mod, ar, parse_expr(disp) if disp is not None else None)


def indirect_text(mod: int, ar: int, disp: int | None) -> str:
    """TI text of an indirect operand (``disp`` printed for modes 0-7)."""
    if mod == INDIRECT_PLAIN:
        return f"*AR{ar}"
    if mod == INDIRECT_BITREV:
        return f"*AR{ar}++(IR0)B"
    group, kind = divmod(mod, 8)
    index = (str(disp), "IR0", "IR1")[group]
    if kind < 4:
        return f"*{('+', '-', '++', '--')[kind]}AR{ar}({index})"
    return f"*AR{ar}{('++', '--')[kind % 2]}({index}){'%' if kind >= 6 else ''}"

