"""Assemble a TI-syntax test program, load it into the simulator, run it (tests/test_iss*.py)."""

import textwrap

from firmware_model.asm import assemble
from firmware_model.iss import Machine

TEXT, RAM0, RAM1 = 0x000400, 0x87FE00, 0x87FF00
BASES = {".text": TEXT, ".data": RAM0, "ram1": RAM1}
M32 = 0xFFFFFFFF


def run(source, *, regs=None, budget=10_000, bases=BASES, **machine):
    """(machine, RunResult, Program) after running ``source`` from .text's first word.

    ``source`` is dedented: its labels start in column 1, its instructions are indented.
    """
    prog = assemble(textwrap.dedent(source), bases)
    m = Machine(**machine)
    m.load(prog.image(), entry=bases[".text"])
    for name, value in (regs or {}).items():
        m[name] = value
    result = m.run(budget)
    return m, result, prog


def signed(x, bits=32):
    """Two's-complement value of the low ``bits`` of x."""
    x &= (1 << bits) - 1
    return x - (1 << bits) if x >> (bits - 1) else x


def flags(m):
    """ST without GIE: the IDLE that ends a test program sets GIE (SPRU031 ch. 13, IDLE)."""
    return m["ST"] & ~0x2000
