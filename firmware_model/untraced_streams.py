"""Instruction streams of the firmware's fixed sequences, for the modelled schedule.

The kernels the tracer does not trace are fixed instruction mixes (firmware_model.program,
firmware_model.undecided); these are the same instructions in the order the ISR issues them,
each naming the values it reads and writes (firmware_model.schedule.Instr), so the schedule
folds, pairs and loops them like a traced kernel.  Every stream's mix equals the mix the
firmware charges (:func:`mix`; firmware_model.modelled.model_schedules refuses a stream
whose mix differs, tests/test_schedule.py checks each against its source).

``mem`` is where the kernel's words are (schedule.ONCHIP or EXTERNAL): a load's source, a
store's destination, a word read as a memory operand.
"""

from __future__ import annotations

from collections import Counter

from firmware_model.schedule import Instr

__all__ = ["acquire", "decision", "window_count", "mix"]


def mix(stream) -> Counter:
    """The instruction mix of a stream."""
    return Counter(i.op for i in stream)


def acquire(mem: str) -> list[Instr]:
    """The photo-switch words and the three samples (program.Firmware._acquire_words): LDI the
    pulse flag (the keyphasor reads it), the latch and the tick count; count + period (ADDI3,
    the period word a memory operand), delta ticks = count - latch (SUBI); the count stored,
    the flag cleared (STI each); then delta, y1 and y2 each FLOAT, MPYF by its scale (LDF of
    the constant), STF."""
    out = [Instr("LDI", ("flag",), (), (mem,)), Instr("LDI", ("latch",), (), (mem,)),
           Instr("LDI", ("count",), (), (mem,)),
           Instr("ADDI", ("count'",), ("count",), (mem,)),
           Instr("SUBI", ("ticks",), ("count'", "latch")),
           Instr("STI", ("count word",), ("count'",), (mem,)),
           Instr("STI", ("flag word",), ("zero",), (mem,))]
    for name, src in (("delta", "ticks"), ("y1", "code1"), ("y2", "code2")):
        out += [Instr("FLOAT", (f"{name} f",), (src,)),
                Instr("LDF", (f"{name} scale",), (), (mem,)),
                Instr("MPYF", (name,), (f"{name} f", f"{name} scale")),
                Instr("STF", (f"{name} word",), (name,), (mem,))]
    return out


def decision(mem: str, *, rails: bool, flat: bool) -> list[Instr]:
    """A window end's undecided rule and alarm update (undecided.decision_mix, program._DECIDE).

    Reason: LDI the keyphasor flag, AND the needs-angle constant; with ``rails`` per probe LDI
    its rail count, LDI 0 (the bit), CMPI half the window, LDIcond the bit, OR it in, STI 0 to
    the count; with ``flat`` per probe LDI 0, LDF the std, CMPF the step, LDIcond the bit, OR;
    CMPI reason 0, NEGI the reason, LDIcond it into the class word; STI 0 to the flag.  Alarm:
    LDI the class, the run and the alarm; CMPI class normal, ADDI run + 1, LDIcond 0 on normal,
    LDIcond the old run when undecided (held); CMPI run latch, LDIcond the alarm; STI run,
    alarm.
    """
    out = [Instr("LDI", ("flag",), (), (mem,)), Instr("AND", ("reason",), ("flag",), (mem,))]
    reason = "reason"
    for p in (1, 2) if rails else ():
        bit, hit, new = f"clip{p}", f"over{p}", f"reason+clip{p}"
        out += [Instr("LDI", (f"count{p}",), (), (mem,)), Instr("LDI", (bit,), (), (mem,)),
                Instr("CMPI", (hit,), (f"count{p}",), (mem,)),
                Instr("LDIcond", (bit + "'",), (hit, bit), (mem,)),
                Instr("OR", (new,), (reason, bit + "'")),
                Instr("STI", (f"count{p} word",), ("zero",), (mem,))]
        reason = new
    for p in (1, 2) if flat else ():
        bit, low, new = f"flat{p}", f"low{p}", f"reason+flat{p}"
        out += [Instr("LDI", (bit,), (), (mem,)), Instr("LDF", (f"std{p}",), (), (mem,)),
                Instr("CMPF", (low,), (f"std{p}",), (mem,)),
                Instr("LDIcond", (bit + "'",), (low, bit), (mem,)),
                Instr("OR", (new,), (reason, bit + "'"))]
        reason = new
    out += [Instr("CMPI", ("undecided",), (reason,)), Instr("NEGI", ("-reason",), (reason,)),
            Instr("LDI", ("class",), (), (mem,)),
            Instr("LDIcond", ("class'",), ("undecided", "-reason", "class")),
            Instr("STI", ("flag word",), ("zero",), (mem,)),
            Instr("LDI", ("run",), (), (mem,)), Instr("LDI", ("alarm",), (), (mem,)),
            Instr("CMPI", ("fault",), ("class",), (mem,)),
            Instr("ADDI", ("run+1",), ("run",), (mem,)),
            Instr("LDIcond", ("run'",), ("fault", "run+1"), (mem,)),
            Instr("LDIcond", ("run''",), ("undecided", "run'", "run")),
            Instr("CMPI", ("latched",), ("run''",), (mem,)),
            Instr("LDIcond", ("alarm'",), ("latched", "alarm"), (mem,)),
            Instr("STI", ("run word",), ("run''",), (mem,)),
            Instr("STI", ("alarm word",), ("alarm'",), (mem,))]
    return out


def window_count(mem: str, n, first=None) -> list[Instr]:
    """The window count's update before its 1/n (dsp.window_stats.window_inverse): ADDI3 the
    count word and one into ``n``, the value the routine's FLOAT reads, and with range lanes
    the first-sample test CMPI ``n`` into ``first`` (window_first)."""
    out = [Instr("ADDI", (n,), (), (mem, mem))]
    if first is not None:
        out.append(Instr("CMPI", (first,), (n,), (mem,)))
    return out
