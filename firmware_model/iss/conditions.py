"""Condition codes as a 20 x 128 truth table over ST bits 6-0 (SPRU031 ch. 13, Table 13-2).

The rules are written once here, as the guide states them over C, V, Z, N, UF, LV, LUF; the
simulator's loop looks a condition up as ``table[cond, st & 0x7F]``.
"""

import numpy as np

from ..asm.encoding import CONDITIONS

__all__ = ["CONDITION_RULES", "condition_table"]

CONDITION_RULES = {
    "U": lambda c, v, z, n, uf, lv, luf: True,
    "LO": lambda c, v, z, n, uf, lv, luf: c,
    "LS": lambda c, v, z, n, uf, lv, luf: c or z,
    "HI": lambda c, v, z, n, uf, lv, luf: not c and not z,
    "HS": lambda c, v, z, n, uf, lv, luf: not c,
    "EQ": lambda c, v, z, n, uf, lv, luf: z,
    "NE": lambda c, v, z, n, uf, lv, luf: not z,
    "LT": lambda c, v, z, n, uf, lv, luf: n,
    "LE": lambda c, v, z, n, uf, lv, luf: n or z,
    "GT": lambda c, v, z, n, uf, lv, luf: not n and not z,
    "GE": lambda c, v, z, n, uf, lv, luf: not n,
    "NV": lambda c, v, z, n, uf, lv, luf: not v,
    "V": lambda c, v, z, n, uf, lv, luf: v,
    "NUF": lambda c, v, z, n, uf, lv, luf: not uf,
    "UF": lambda c, v, z, n, uf, lv, luf: uf,
    "NLV": lambda c, v, z, n, uf, lv, luf: not lv,
    "LV": lambda c, v, z, n, uf, lv, luf: lv,
    "NLUF": lambda c, v, z, n, uf, lv, luf: not luf,
    "LUF": lambda c, v, z, n, uf, lv, luf: luf,
    "ZUF": lambda c, v, z, n, uf, lv, luf: z or uf,
}
"""Condition mnemonic -> rule over the flags (ST bit order: C V Z N UF LV LUF)."""


def condition_table() -> np.ndarray:
    """``table[code, st & 0x7F]``: 1 where the condition holds (codes without a rule: 0)."""
    table = np.zeros((32, 128), dtype=np.int64)
    for name, rule in CONDITION_RULES.items():
        for st in range(128):
            bits = [bool(st >> k & 1) for k in range(7)]
            table[CONDITIONS[name], st] = bool(rule(*bits))
    return table
