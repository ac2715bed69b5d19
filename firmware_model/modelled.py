"""The modelled schedules: each kernel's instruction stream scheduled by firmware_model.schedule
and handed to the ledger (accounting.Ledger.model), for every engine alike.

The traced kernels' streams are the sections of the ISR tape and of the window ends
(firmware_model.isr_tapes), the fixed ones (acquire, decision) come from
firmware_model.untraced_streams.  firmware_model.target calls :func:`model_schedules` after it
attaches the ledger to the firmware.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

from dsp.formats import make_arith
from dsp.trace.interp import FORMATS as TRACED_FORMATS
from dsp.trace.tracer import trace_paths
from firmware_model import untraced_streams
from firmware_model.accounting import expand
from firmware_model.isr_tapes import isr_tape, net_key, window_ends
from firmware_model.program import Firmware
from firmware_model.schedule import EXTERNAL, ONCHIP, schedule, traced, traced_stream

__all__ = ["model_schedules", "table_counts"]

_SCHEDULES: dict = {}       # _schedule_key -> each kernel's (base, modelled cycles)
_SCHEDULES_KEPT = 16        # the most recent firmwares' schedules (a tables image each)


def model_schedules(fw: Firmware) -> None:
    """Give ``fw``'s ledger the modelled schedule of each kernel (:func:`_modelled`), built
    once per process for each firmware that would build the same ones (:func:`_schedule_key`):
    a replay pays the tracing and scheduling once, not at every run.  Formats the tracer does
    not run (the fixed-point ones) keep the ledger's plain pricing."""
    if fw.fmt not in TRACED_FORMATS:
        return
    key = _schedule_key(fw)
    if key not in _SCHEDULES:
        if len(_SCHEDULES) >= _SCHEDULES_KEPT:
            _SCHEDULES.pop(next(iter(_SCHEDULES)))       # the oldest
        _SCHEDULES[key] = _modelled(fw)
    for name, (base, cycles) in _SCHEDULES[key].items():
        fw.ledger.model(name, base, cycles)


def _schedule_key(fw: Firmware) -> tuple:
    """Everything :func:`_modelled` reads: the tables' settings and format (the traced tape),
    where each kernel's memory operands are, the quantized network and the selected features
    (the window ends' trace: its structure, its constants), the front end (the acquire and
    decision mixes)."""
    mem = tuple(sorted((k, *(_mem(fw, k, of) for of in _OPERANDS)) for k in fw.ledger.homes))
    fixed = (tuple(sorted(fw.acquire_counts().items())), fw.adc is not None)
    return fw.fdi, fw.fmt, mem, net_key(fw), fixed


def _modelled(fw: Firmware) -> dict:
    """The modelled schedule of each kernel, name -> (base, cycles) (accounting.Ledger.model):
    the traced ones from the settled ISR tape (keyphasor, chain, coefficients, orders, window
    with its count and 1/n: the root path's sections) and the window ends
    (:func:`firmware_model.isr_tapes.window_ends`), the fixed ones (acquire, decision) from their
    instruction streams (firmware_model.untraced_streams); memory operands where the array they
    touch is placed (a kernel's own words: its scratch array's region where the ledger has one, the
    recall's ``sonfin_scratch``, else its home array's; its constants: its home array's, the
    recall's tables; schedule.traced_stream), the recall's loops over the tables' counts
    (:func:`table_counts`), for every engine alike."""
    out = {}
    tape = isr_tape(fw, True).paths[0]
    for root in (tape, *window_ends(fw)):
        counts, spans = root.sections(), root.section_ops()
        for name, span in spans.items():
            if name:
                mem, const_mem, lit_mem = (_mem(fw, name, of) for of in _OPERANDS)
                trips = table_counts(fw) if name == "sonfin" else frozenset()
                before, once = _window_once(fw, tape, mem) if name == "window" else ((), {})
                base, sched = traced(root, span, counts[name] + Counter(once), mem, expand,
                                     trips, before, const_mem, lit_mem)
                out[name] = (base, sched.cycles)
    fixed = {"acquire": (untraced_streams.acquire(_mem(fw, "acquire")), fw.acquire_counts())}
    if fw.net is not None:
        fixed["decision"] = (untraced_streams.decision(_mem(fw, "decision"),
                                                    rails=fw.adc is not None,
                                                    flat=fw.fdi.signal), fw.decision_counts())
    for name, (stream, charged) in fixed.items():
        if untraced_streams.mix(stream) != charged:
            raise ValueError(f"{name}: the stream's mix {dict(untraced_streams.mix(stream))} is "
                             f"not the charged {dict(charged)} (firmware_model.untraced_streams)")
        out[name] = (charged, schedule(stream).cycles)
    return out


_OPERANDS = ("scratch", "home", "literals")
"""The memory operands of a kernel by where they live: its own stored words, the words it
reads from its home (the recall's tables), the code's literal constants."""


def _mem(fw: Firmware, kernel: str, of: str = "home") -> str:
    """Where ``kernel``'s memory operands ``of`` (_OPERANDS) are, as a region kind: its home
    array's; its own stored words at its scratch region where it has one (accounting.Ledger's
    ``scratch``: the recall's ``sonfin_scratch``), its literal constants at its literals
    region where it has one (the recall's ``sonfin_constants``), else the home's."""
    home = fw.ledger.homes.get(kernel)
    if of != "home":
        home = getattr(fw.ledger, of).get(kernel, home)
    return EXTERNAL if home is not None and home.kind == "external" else ONCHIP


def _window_once(fw: Firmware, tape, mem: str) -> tuple[list, Counter]:
    """The window's once-per-sample part as instructions ahead of its lanes, and their counts:
    the count's ADDI and first-sample CMPI (untraced_streams.window_count) into the tape's
    ``first``, then 1/n (window_inverse's FLOAT and recip, traced) into its ``inv_n``."""
    def step(ar, s, x):
        return {}, {"inv": ar.recip(ar.float_(x["n"]))}

    path = trace_paths(step, make_arith(fw.fmt), {}, {"n": "int"})[0][0]
    stream, _ = traced_stream(path, [(0, len(path.ops))], mem, expand)
    n, inv = ("i", path.inputs["n"]), path.outputs["inv"][:2]
    names = {n: "n", inv: ("v", tape.inputs["inv_n"])}
    rename = lambda vals: tuple(names.get(v, ("once", v)) for v in vals)   # noqa: E731
    first = ("i", tape.inputs["first"]) if fw.n_range else None
    count = untraced_streams.window_count(mem, "n", first)
    return count + [replace(i, dst=rename(i.dst), src=rename(i.src)) for i in stream], \
        path.counts + untraced_streams.mix(count)


def table_counts(fw: Firmware) -> frozenset:
    """The loop counts of the SONFIN recall: n inputs, M functions, R rules, O outputs."""
    net = fw.tables.network
    return frozenset({net.n_inputs, len(net.mf_centre), net.n_rules, net.n_outputs})
