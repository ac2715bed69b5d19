"""The firmware as one interrupt-driven image on the ISS (firmware_model.asmgen.image): under
timer 0 the sample ISR runs the settling and the settled ISR programs, the background loop
hands the state over after the settling time and runs the window end; the host link carries
every window's features and scores, bit for bit the c3x model's, and the decision taken from
them is the model's wherever the model decides (the windows it flags -- keyphasor lost -- are
flagged by the host, not yet by the image).  CT and DT tables, through a keyphasor dropout.

Exact equality is the tolerance: the programs compute the tapes' c3x rules (docs/asmgen.md) on
the model's own input words (the host stages the acquisition).  At a timer period shorter
than the window end, TINT0 preempts the background mid-computation: the results must not
change, which holds the ISR's context save -- a planted fault (one register left unsaved)
breaks them.  The cycle counts asserted are the ISS's own and bounded by the period only.
"""

import re

import numpy as np
import pytest
from test_asm_encoding import ROWS, SKIPPED
from test_compiled_isr import _tables, recording  # noqa: F401  (the fixture)

from dsp.formats import make_arith
from dsp.sonfin import class_index
from firmware_model.asm import assemble_statement, disassemble
from firmware_model.asm.encoding import CONDITIONS
from firmware_model.asmgen import image as image_module
from firmware_model.asmgen.image import build_image, run_image, stage_inputs
from firmware_model.compiled_isr import tape_state
from firmware_model.isr_tapes import isr_tape
from firmware_model.target import Target, TargetConfig, TargetRun

SETTLE_S = 0.73


def _model_and_image(model, rec, period=None):
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE_S, engine="interp"))
    target.boot(_tables(model))
    want = target.run([rec])
    run = TargetRun(target, target.tables.config, [rec], ("r",), None, None)
    fw = run.firmware(1)
    img = build_image(fw, period=period or run.timer.period)
    state = {name: tape_state(fw, isr_tape(fw, settled))
             for name, settled in (("isr_settling", False), ("isr", True))}
    got = run_image(img, stage_inputs(fw, run, rec), regions=target.regions, state=state)
    return want, got, fw, run


def _same(want, got, fw) -> bool:
    if len(got.windows) != len(want.windows):
        return False
    c3x = make_arith("c3x")
    for w, (feats, scores) in zip(want.windows, got.windows):
        decided = w.reason is None           # the window flags (keyphasor lost) are the host's
        if not (np.array_equal(np.asarray(fw.ar.decode(feats), float), np.array(w.features))
                and np.array_equal(np.asarray(fw.ar.decode(scores), float), np.array(w.scores))
                and (not decided or int(class_index(c3x, list(scores))) == w.decision)):
            return False
    return True


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_the_image_sends_the_models_windows(model, recording):  # noqa: F811
    want, got, fw, run = _model_and_image(model, recording)
    assert len(want.windows) == 7 and _same(want, got, fw)
    assert sum(w.reason is None for w in want.windows) >= 4       # decisions compared
    samples = len(recording.y1)
    assert got.interrupts == samples and got.missed == 0
    budget = run.timer.budget_cycles
    assert 0 < got.isr_cycles.min() and got.isr_cycles.max() < budget
    ends = [c for c in got.background_cycles if c > 1000]       # the window ends
    assert len(ends) == len(want.windows) and max(ends) < budget


def test_a_preempted_background_gives_the_same_windows(recording):  # noqa: F811
    """Timer 0 at 4000 ticks (8000 cycles a sample): the window end (~16 000 cycles) is
    interrupted twice or more, the ISR (~3000) still fits its period."""
    want, got, fw, _ = _model_and_image("ct", recording, period=4000)
    assert got.missed == 0 and got.isr_cycles.max() < 8000
    assert _same(want, got, fw)


def test_a_register_left_unsaved_changes_the_windows(recording, monkeypatch):  # noqa: F811
    monkeypatch.setattr(image_module, "REGISTERS", tuple(f"R{i}" for i in range(1, 8)))  # no R0
    want, got, fw, _ = _model_and_image("ct", recording, period=4000)
    assert not _same(want, got, fw)


# ---- the image's instruction forms against the independent vectors ------------------------------

_REGISTER = re.compile(r"(R[0-7]|AR[0-7]|DP|SP|ST|IE|IF|IOF|BK|IR[01]|RC|RS|RE)", re.I)
_COND = re.compile(r"LD([FI])(%s)" % "|".join(sorted(CONDITIONS, key=len, reverse=True)))


def _form(text: str) -> tuple:
    """An instruction's form from its disassembly: the mnemonic (a conditional load as LDFcond
    or LDIcond: the condition is a field), and per operand its addressing class -- register,
    direct, indirect, immediate (the register number, the address and the indirect mode are
    field values; the modes are compared on their own)."""
    mnemonic, _, rest = text.partition(" ")
    m = _COND.fullmatch(mnemonic.upper())
    name = f"LD{m.group(1)}cond" if m and m.group(2) != "U" else mnemonic.upper()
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
