"""`rotorfdi bench iss [--json]`: the instruction-set simulator's speed on one core.

Two programs, each run with the cycle model on and off (``Machine(cycles=...)``), after a
warm-up run that compiles the loop (or loads it from numba's cache):

* ``fir``: a 64-tap FIR (MPYF3, LDF, RPTS 62 of MPYF3 || ADDF3 over circular buffers in RAM0
  and RAM1, ADDF, STF) inside a DBU loop, code in STRB0;
* ``mixed``: a 240-word RPTB body of straight-line code with mixed addressing: circular and
  indexed indirect, displacement, direct, register and immediate operands, integer and float,
  2- and 3-operand, a conditional load, a parallel pair, stores to both RAM blocks.

Per case: simulated instructions per wall second (the best of three timed runs of
``INSTRUCTIONS`` words), and with the cycle model the cycles per instruction.  ``passed`` is
every case at the target of ``TARGET`` instructions/s; the machine's load average before and
after is in the object, since another process on a core slows every figure.
"""

from __future__ import annotations

import os
import time

from firmware_model.asm import assemble
from firmware_model.iss import Machine

__all__ = ["measure", "main", "PROGRAMS", "TARGET"]

TARGET = 10_000_000
INSTRUCTIONS = 10_000_000
TEXT, RAM0, RAM1 = 0x000400, 0x87FE00, 0x87FF00

_FIR = """
start
loop    MPYF3 *AR0++%, *AR1++%, R0
        LDF 0, R2
        RPTS 62
        MPYF3 *AR0++%, *AR1++%, R0
     || ADDF3 R0, R2, R2
        ADDF R0, R2
        STF R2, *AR2
        DBU AR7, loop
        IDLE
"""

_MIXED_BLOCK = """
        LDF *AR0++%, R0
        ADDF3 *AR1++%, R0, R1
        MPYF3 R1, *AR0++(IR0)%, R2
        LDI @0x87FEC0, R3
        ADDI R3, R4
        STF R2, *AR3++%
        SUBF R2, R1
        LDF *+AR2(3), R5
        CMPF R5, R1
        LDFGT R1, R5
        MPYF3 *AR0++%, *AR1++%, R0
     || ADDF3 R0, R2, R2
        STI R4, @0x87FEC1
        AND 0xFF, R4
        FLOAT R4, R6
        MPYF 0.5, R6
        ADDI *AR2, R7
        STF R6, *-AR3(2)
        LSH -1, R7
        XOR R3, R7
        FIX R6, R3
"""


def _mixed() -> str:
    body = _MIXED_BLOCK.strip("\n").splitlines()                     # indented: no labels
    lines = [line for _ in range(240 // 20) for line in body]       # 12 x 20 words
    lines[-1] = "end" + lines[-1][3:]
    return "start\n        RPTB end\n" + "\n".join(lines) + "\n        IDLE\n"


PROGRAMS = {
    "fir": (_FIR, {"AR0": RAM0, "AR1": RAM1, "AR2": RAM1 + 0xF0, "BK": 64, "AR7": 0x7FFFFF}),
    "mixed": (_mixed(), {"AR0": RAM0, "AR1": RAM1, "AR2": RAM0 + 0x80, "AR3": RAM1 + 0x80,
                         "IR0": 1, "BK": 64, "DP": 0x87, "RC": 0x7FFFFFFF}),
}
"""name -> (source, registers set before the run)."""


def _machine(name: str, cycles: bool) -> Machine:
    source, regs = PROGRAMS[name]
    prog = assemble(source, {".text": TEXT, ".data": RAM0})
    m = Machine(cycles=cycles)
    m.load(prog.image(), entry=TEXT)
    for reg, value in regs.items():
        m[reg] = value
    return m


def _case(name: str, cycles: bool, instructions: int) -> dict:
    m = _machine(name, cycles)
    start = time.perf_counter()
    m.run(1000)                                   # compile, or load from numba's cache
    warm = time.perf_counter() - start
    best, spent = float("inf"), 0
    for _ in range(3):
        before = m.cycles
        start = time.perf_counter()
        result = m.run(instructions)
        best = min(best, time.perf_counter() - start)
        spent = m.cycles - before
        if result.status != "budget":
            raise RuntimeError(f"bench iss {name}: the program stopped ({result.status})")
    rate = instructions / best
    out = {"program": name, "cycle_model": cycles, "instructions": instructions,
           "wall_s": best, "instructions_per_s": rate, "warm_up_s": warm,
           "meets_target": rate >= TARGET}
    if cycles:
        out["cycles_per_instruction"] = spent / instructions
    return out


def measure(instructions: int = INSTRUCTIONS) -> dict:
    """Every program with the cycle model on and off (see the module docstring)."""
    load_before = os.getloadavg()
    cases = [_case(name, cycles, instructions) for name in PROGRAMS for cycles in (True, False)]
    return {"cases": cases, "target_instructions_per_s": TARGET,
            "load_average_before": [round(x, 2) for x in load_before],
            "load_average_after": [round(x, 2) for x in os.getloadavg()],
            "passed": all(c["meets_target"] for c in cases)}


def main(json: bool = False) -> dict:
    """Run and print the table (or return the object for --json)."""
    res = measure()
    if not json:
        print(f"ISS speed on one core, {INSTRUCTIONS:,} instructions a run (best of 3), "
              f"target {TARGET / 1e6:g} M/s; load average {res['load_average_before']}")
        print(f"{'program':<8} {'cycles':>6} {'M instr/s':>10} {'cycles/instr':>13} "
              f"{'warm-up s':>10}")
        for c in res["cases"]:
            cpi = f"{c['cycles_per_instruction']:.3f}" if c["cycle_model"] else "-"
            print(f"{c['program']:<8} {'on' if c['cycle_model'] else 'off':>6} "
                  f"{c['instructions_per_s'] / 1e6:>10.1f} {cpi:>13} {c['warm_up_s']:>10.2f}")
        print("passed" if res["passed"] else "FAILED: below the target")
    return res
