"""The firmware as one interrupt-driven image on the ISS (firmware_model.asmgen.image): the
ISS's devices get the ADC codes and the photo switch's edges, nothing else; on the chip the
acquisition, the photo-switch latch, the settling and the settled ISR programs under timer 0,
the background's state handover, window end, decision (class, undecided rule, alarm) and the
records on the host link.  Those words must be the c3x model's records (firmware_model.hostlink
.encode_record) word for word -- given the chip's latches where any differs from the model's
constant-latency one (TargetConfig.latency_cycles: the idle CPU's), which may only be a few
ticks later, and for few pulses.  CT and DT tables, through a keyphasor
dropout (undecided windows: the class word carries the reason).

Exact equality is the tolerance: the programs compute the tapes' c3x rules (docs/asmgen.md);
the wrapper's acquisition is the model's FLOAT, MPYF, STF of the same constants.  At a timer
period shorter than the window end, TINT0 preempts the background mid-computation: the
records must not change, which holds the ISR's context save -- a planted fault (one register
left unsaved) breaks them, as do a wrong reason bit and lanes the background leaves
uncleared.  The cycle counts asserted are the ISS's own and bounded by the period only.
"""

import re
from dataclasses import replace

import numpy as np
import pytest
from test_asm_encoding import ROWS, SKIPPED
from test_compiled_isr import _tables, recording  # noqa: F401  (the fixture)

from firmware_model.asm import assemble_statement, disassemble
from firmware_model.asm.encoding import CONDITIONS
from firmware_model.asmgen import image as image_module
from firmware_model.asmgen import wrapper as wrapper_module
from firmware_model.asmgen.image import (
    build_image,
    check_streams,
    image_inputs,
    model_on_latches,
    record_words,
    run_image,
)
from firmware_model.compiled_isr import tape_state
from firmware_model.isr_tapes import isr_tape
from firmware_model.target import Target, TargetConfig, TargetRun

SETTLE_S = 0.73
LATE_TICKS = 6
"""How much later than the model's constant-latency latch the chip may read timer 1: INT0 is
held off at most 8 one-cycle words at a stretch (ANDN to OR of GIE in the sample ISR; the
TINT0 entry to its OR of GIE; POP ST to RETI), after the instruction in progress (at most 4
cycles: a branch or CALL): 12 cycles, 6 ticks."""


def _image_run(model, rec, period=None):
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE_S, engine="interp"))
    target.boot(_tables(model))
    run = TargetRun(target, target.tables.config, [rec], ("r",), None, None)
    fw = run.firmware(1)
    img = build_image(fw, period=period or run.timer.period)
    state = {name: tape_state(fw, isr_tape(fw, settled))
             for name, settled in (("isr_settling", False), ("isr", True))}
    codes, times, pulse, ticks = image_inputs(run, rec)
    got = run_image(img, codes, times, t0=rec.t0, regions=target.regions, state=state,
                    f_h1=2 * run.timer.f_timer)
    return target, run, got, (pulse, ticks)


def _words(target, trace, rec) -> np.ndarray:
    return record_words(trace.windows, rec, target.tables.selection.indices)


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_the_image_sends_the_models_records(model, recording):  # noqa: F811
    target, run, got, (pulse, ticks) = _image_run(model, recording)
    assert got.pulse.sum() > 50 and np.array_equal(got.pulse, pulse)
    late = ticks[got.pulse] - got.ticks[got.pulse]              # the model's latch: the idle
    assert late.min() >= 0 and late.max() <= LATE_TICKS         # CPU's latency, the least
    assert np.count_nonzero(late) <= got.pulse.sum() // 10
    want = target.run([recording]) if not late.any() else \
        model_on_latches(target.config, target.tables, recording, got.pulse, got.ticks)
    assert len(want.windows) == 7
    assert {w.decision for w in want.windows} >= {-1}                  # the dropout's
    assert sum(w.reason is None for w in want.windows) >= 4
    assert np.array_equal(got.records, _words(target, want, recording))
    samples = len(recording.y1)
    assert got.interrupts == samples and got.missed == 0
    assert got.photo_calls >= got.pulse.sum()                   # (and any before sample 0)
    assert got.photo_cycles >= got.photo_calls * run.firmware(1).photo_isr_cycles()
    budget = run.timer.budget_cycles
    assert 0 < got.isr_cycles.min() and got.isr_cycles.max() < budget
    ends = [c for c in got.background_cycles if c > 1000]       # the window ends
    assert len(ends) == len(want.windows) and max(ends) < budget


def _same_as_model(target, got, rec) -> bool:
    want = model_on_latches(target.config, target.tables, rec, got.pulse, got.ticks)
    words = _words(target, want, rec)
    return words.shape == got.records.shape and bool(np.array_equal(words, got.records))


def test_a_preempted_background_gives_the_same_records(recording):  # noqa: F811
    """Timer 0 at 4000 ticks (8000 cycles a sample): the window end (~16 000 cycles) is
    interrupted twice or more, the ISR (~3000) still fits its period.  The pulses fall on other
    samples at that rate: the model is given the latches the image took."""
    target, _, got, _ = _image_run("ct", recording, period=4000)
    assert got.missed == 0 and got.isr_cycles.max() < 8000
    assert _same_as_model(target, got, recording)


def test_a_register_left_unsaved_changes_the_records(recording, monkeypatch):  # noqa: F811
    monkeypatch.setattr(wrapper_module, "SAVED", tuple(f"R{i}" for i in range(1, 6)))
    target, _, got, _ = _image_run("ct", recording, period=4000)
    assert not _same_as_model(target, got, recording)


def test_lanes_left_uncleared_change_the_records(recording, monkeypatch):  # noqa: F811
    """The settled ISR program has no restart select (isr_tape's ``cleared``): the background
    clears the accumulating lanes at each window end -- leave the order means out and the
    windows after the first differ."""
    monkeypatch.setattr(image_module, "CLEARED", ("win.m", "win.s", "win.b"))
    target, _, got, _ = _image_run("ct", recording)
    assert not _same_as_model(target, got, recording)


def test_the_check_leaves_the_runs_input_events_as_counted(recording):  # noqa: F811
    """check_streams (rotorfdi run --engine iss) reads each recording's inputs once more: the
    run's events -- here ADC samples clipped by spikes past the range -- stay counted once."""
    y1 = np.where(np.arange(len(recording.y1)) % 300 == 7, 1e6, recording.y1)
    rec = replace(recording, y1=y1)
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE_S, engine="interp"))
    target.boot(_tables("ct"))
    want = target.run([rec])
    run = TargetRun(target, target.tables.config, [rec], ("r",), None, None)
    run.inputs([rec])                                   # what the run's own replay counts
    before = dict(run.events)
    assert before["adc_clipped"] == want.events["adc_clipped"] >= 3
    check = check_streams(run, [rec], [want.windows])
    assert dict(run.events) == before and check.equal_given_latches


def test_a_wrong_reason_bit_changes_the_records(recording, monkeypatch):  # noqa: F811
    monkeypatch.setattr(wrapper_module, "KEYPHASOR", 2)
    target, _, got, _ = _image_run("ct", recording)
    assert not _same_as_model(target, got, recording)


# ---- the image's instruction forms against the independent vectors ------------------------------

_REGISTER = re.compile(r"(R[0-7]|AR[0-7]|DP|SP|ST|IE|IF|IOF|BK|IR[01]|RC|RS|RE)", re.I)
_CONDS = "|".join(sorted(CONDITIONS, key=len, reverse=True))
_COND = re.compile(r"LD([FI])(%s)" % _CONDS)
_BRANCH = re.compile(r"B(%s)(D?)" % _CONDS)


def _form(text: str) -> tuple:
    """An instruction's form from its disassembly: the mnemonic (a conditional load as LDFcond
    or LDIcond, a conditional branch as Bcond or BcondD: the condition is a field -- the
    vectors hold every condition's branch, and the delayed one's bit), and per operand its
    addressing class -- register, direct, indirect, immediate (the register number, the
    address and the indirect mode are field values; the modes are compared on their own)."""
    mnemonic, _, rest = text.partition(" ")
    m = _COND.fullmatch(mnemonic.upper())
    name = f"LD{m.group(1)}cond" if m and m.group(2) != "U" else mnemonic.upper()
    b = _BRANCH.fullmatch(name)
    name = f"Bcond{b.group(2)}" if b and b.group(1) not in ("U", "") else name
    ops = [o.strip() for o in rest.split(",")] if rest.strip() else []
    return (name, tuple("reg" if _REGISTER.fullmatch(o) else "@" if o.startswith("@") else
                        "*" if o.startswith("*") else "imm" for o in ops))


def _mode(operand: str) -> str:
    return re.sub(r"AR[0-7]", "AR", re.sub(r"\((\d+|IR[01])\)", "(.)", operand.upper()))


def test_every_instruction_form_of_the_image_is_among_the_binutils_vectors():
    """The image's code words (three programs, the wrapper) in forms that GNU binutils' tic4x
    vectors exercise -- each vector compared to the assembler's word by tests/test_asm_encoding.py
    -- and every indirect mode among theirs; each word disassembles and assembles back."""
    vectors = [r for r in ROWS if (r["source_file"], r["source"]) not in SKIPPED]
    texts = [disassemble(r["w"], r["pc"]) for r in vectors]
    known = {_form(t) for t in texts}
    modes = {_mode(o) for t in texts for o in re.findall(r"\*[^,|]*", t)}
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE_S))
    target.boot(_tables("ct"))
    run = TargetRun(target, target.tables.config, [], (), None, None)
    img = build_image(run.firmware(1), period=run.timer.period)
    code = dict(img.wrapper.sections[".text"])
    for _, prog in img.programs.values():
        code.update(prog.sections[".text"])
    used, used_modes = set(), set()
    for address, word in code.items():
        text = disassemble(word, address)
        assert assemble_statement(text, address) == word, (hex(address), text)
        used.add(_form(text))
        used_modes |= {_mode(o) for o in re.findall(r"\*[^,|]*", text)}
    assert len(used) > 40 and used <= known, sorted(used - known)
    assert used_modes <= modes, sorted(used_modes - modes)
