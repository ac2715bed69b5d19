"""Assembler expressions: numbers, symbols, + - * / and parentheses.

Numbers: decimal, ``0x1F`` or ``1Fh`` hexadecimal (a leading digit), decimal fractions and
exponents (``3.5``, ``1e-3``) for float operands.  ``/`` divides integers toward zero.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .errors import AsmError

__all__ = ["Expr", "parse_expr"]

_TOKEN = re.compile(r"""\s*(?:
    (?P<hex>0[xX][0-9A-Fa-f]+|[0-9][0-9A-Fa-f]*[hH](?![\w]))
  | (?P<num>(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<sym>[A-Za-z_.$][\w.$]*)
  | (?P<op>[-+*/()])
)""", re.VERBOSE)


@dataclass(frozen=True)
class Expr:
    """A parsed expression: a tree of ``("num", v)``, ``("sym", name)``, ``("neg", e)`` and
    ``(op, a, b)`` nodes, with the source text for messages."""

    tree: tuple
    text: str

    def symbols(self) -> set[str]:
        """The symbol names the expression uses."""
        out: set[str] = set()

        def walk(node):
            if node[0] == "sym":
                out.add(node[1])
            elif node[0] != "num":
                for child in node[1:]:
                    walk(child)
        walk(self.tree)
        return out

    def value(self, symbols: dict[str, int | float], *, integer: bool = True) -> int | float:
        """Evaluate with ``symbols``; ``integer`` refuses a fractional result."""

        def ev(node):
            kind = node[0]
            if kind == "num":
                return node[1]
            if kind == "sym":
                if node[1] not in symbols:
                    raise AsmError(f"undefined symbol {node[1]!r}")
                return symbols[node[1]]
            if kind == "neg":
                return -ev(node[1])
            a, b = ev(node[1]), ev(node[2])
            if kind == "+":
                return a + b
            if kind == "-":
                return a - b
            if kind == "*":
                return a * b
            if b == 0:
                raise AsmError(f"division by zero in {self.text!r}")
            if isinstance(a, int) and isinstance(b, int):
                q = abs(a) // abs(b)
                return q if (a >= 0) == (b >= 0) else -q
            return a / b

        v = ev(self.tree)
        if integer:
            if isinstance(v, float):
                if v != int(v):
                    raise AsmError(f"{self.text!r} is not an integer")
                v = int(v)
        return v


def parse_expr(text: str) -> Expr:
    """Parse ``text`` as an expression, or raise AsmError naming it."""
    tokens = []
    pos, text_s = 0, text.strip()
    while pos < len(text_s):
        m = _TOKEN.match(text_s, pos)
        if not m or m.end() == pos:
            raise AsmError(f"bad expression {text!r}")
        pos = m.end()
        if m["hex"]:
            h = m["hex"]
            tokens.append(("num", int(h[2:] if h[1] in "xX" else h[:-1], 16)))
        elif m["num"]:
            n = m["num"]
            tokens.append(("num", float(n) if any(c in n for c in ".eE") else int(n)))
        elif m["sym"]:
            tokens.append(("sym", m["sym"]))
        else:
            tokens.append(("op", m["op"]))
    if not tokens:
        raise AsmError("missing expression")
    i = 0

    def peek():
        return tokens[i] if i < len(tokens) else ("end", None)

    def take():
        nonlocal i
        i += 1
        return tokens[i - 1]

    def primary():
        tok = take() if i < len(tokens) else ("end", None)
        if tok[0] in ("num", "sym"):
            return tok
        if tok == ("op", "-"):
            return ("neg", primary())
        if tok == ("op", "+"):
            return primary()
        if tok == ("op", "("):
            node = additive()
            if peek() != ("op", ")"):
                raise AsmError(f"unbalanced parentheses in {text!r}")
            take()
            return node
        raise AsmError(f"bad expression {text!r}")

    def term():
        node = primary()
        while peek() in (("op", "*"), ("op", "/")):
            node = (take()[1], node, primary())
        return node

    def additive():
        node = term()
        while peek() in (("op", "+"), ("op", "-")):
            node = (take()[1], node, term())
        return node

    tree = additive()
    if i != len(tokens):
        raise AsmError(f"bad expression {text!r}")
    return Expr(tree, text.strip())
