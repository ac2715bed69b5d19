"""The 'iss' engine (firmware_model.iss_engine): the compiled ISR's tapes as C3x programs on the
instruction-set simulator give the c3x model's words bit for bit -- every window record (features,
scores, decision: the host-link words), the firmware's state words after the run, the paths taken
-- for CT and DT tables, through a keyphasor dropout and window ends; and a planted fault in one
instruction's encoding, one condition rule or one of the generator's data and flag passes
(docs/asmgen.md) fails the comparison.

Exact equality is the tolerance: the generated code computes each tape row by the c3x rule the
interpreter applies (docs/asmgen.md), on the same words.  The ISS's cycles are its own count
(docs/iss.md); only that they are counted, and cover every period, is asserted here.
"""

import importlib
from dataclasses import replace

import numpy as np
import pytest
from test_compiled_isr import _tables, recording  # noqa: F401  (the fixture)

from dsp.trace.compiled_chain import KEYPHASOR_WORDS, chain_words
from firmware_model.asm import encoding
from firmware_model.asmgen import compact, ops
from firmware_model.compiled_isr import CompiledIsr
from firmware_model.isr_tapes import isr_tape, lanes
from firmware_model.iss import conditions
from firmware_model.iss_engine import IssTape
from firmware_model.memmap import c32_map
from firmware_model.target import Target, TargetConfig, TargetRun


def _target(model: str, engine: str) -> Target:
    target = Target(TargetConfig(fmt="c3x", settle_s=0.73, engine=engine))
    target.boot(_tables(model))
    return target


def _uncycled(windows):
    return [replace(w, cycles=0) for w in windows]


def _words(fw) -> dict:
    """The firmware's state words: keyphasor, chain, band lanes, window accumulators."""
    out = {f"kp.{k}": np.asarray(getattr(fw.kp, k)) for k in KEYPHASOR_WORDS}
    out.update({f"chain.{k}": np.asarray(v) for k, v in chain_words(fw.chain).items()})
    out.update({f"band{i}.{j}": np.asarray(w) for i, pair in enumerate(fw.band)
                for j, w in enumerate(pair)})
    out.update({k: np.asarray(v) for k, v in lanes(fw).items()})
    return out


@pytest.mark.parametrize("model", ["ct", "dt"])
def test_iss_engine_equals_the_c3x_model(model, recording):  # noqa: F811
    want = _target(model, "interp").run([recording])
    got = _target(model, "iss").run([recording])
    assert len(got.windows) == len(want.windows) == 7
    assert _uncycled(got.windows) == _uncycled(want.windows)
    assert want.events["keyphasor_dropouts"] >= 1
    assert got.iss is not None and want.iss is None
    assert got.iss.periods == got.isr.periods == want.isr.periods
    assert got.isr == want.isr                        # the model's count is unchanged
    split = got.iss_split                             # the window end in a background loop
    assert split.windows == 7 and split.isr.periods == got.iss.periods
    assert split.isr.max < got.iss.max and split.background_max > 0 and split.background_fits
    assert {"chain", "window", "sonfin"} <= set(got.iss_kernels)
    assert all(runs > 0 and per > 0 for runs, per in got.iss_kernels.values())
    im = got.iss_image                                # and through the interrupt-driven image
    assert im.streams == 1 and im.windows == 7 and im.equal_given_latches
    assert im.latches_differ <= im.pulses // 10
    assert im.pulses > 50 and im.missed == 0 and 0 < im.isr_max < got.isr.budget


def test_iss_engine_leaves_the_firmware_words_of_the_model(recording):  # noqa: F811
    fws = {}
    for engine in ("interp", "iss"):
        target = _target("dt", engine)
        run = TargetRun(target, target.tables.config, [recording], ("r",), None, None)
        fw = run.firmware(1)
        isr = CompiledIsr(fw, engine=engine, regions=target.regions)
        y1, y2, pulse, timing = run.inputs([recording])
        for a in range(0, len(y1), 211):                  # blocks: windows straddle them
            isr.block(y1[a:a + 211], y2[a:a + 211], pulse[a:a + 211], timing[a:a + 211])
        fws[engine] = fw
    want, got = (_words(fws[e]) for e in ("interp", "iss"))
    assert want.keys() == got.keys()
    for name in want:
        assert np.array_equal(got[name], want[name]), name


# ---- planted faults ---------------------------------------------------------------------------

generator = importlib.import_module("firmware_model.asmgen.generate")   # the package's
# ``generate`` attribute is the function


def _all_keep_flags(self, line, flags):      # every instruction taken to leave ST's flags
    op = line.split()
    return self._slot_of.get(op[1].rstrip(","), flags) if op[0] == "LDI" else flags


FAULTS = {
    "none": lambda mp: None,
    "temporaries packed into one word": lambda mp: mp.setattr(
        compact, "_share", lambda spans: {w: 0 for w in spans}),
    "a STORE into its state while the old value is read": lambda mp: mp.setattr(
        generator, "_coalesce", lambda kernel, uses, reach, f=generator._coalesce: f(
            kernel, {}, reach)),
    "the flags taken to survive every instruction": lambda mp: mp.setattr(
        ops.Emitter, "_flags_after", _all_keep_flags),
    "SUBF3 encoded as ADDF3": lambda mp: mp.setitem(encoding.THREE_OP, "SUBF3",
                                                    encoding.THREE_OP["ADDF3"]),
    "LT read as GT": lambda mp: mp.setitem(conditions.CONDITION_RULES, "LT",
                                           conditions.CONDITION_RULES["GT"]),
}


@pytest.mark.parametrize("fault", FAULTS)
def test_a_planted_fault_fails_the_comparison(fault, recording, monkeypatch):  # noqa: F811
    """The settled ISR tape over 150 samples of the recording, interpreter against ISS: equal
    without a fault, different outputs or state with one."""
    target = _target("ct", "interp")
    run = TargetRun(target, target.tables.config, [recording], ("r",), None, None)
    fw = run.firmware(1)
    isr, tape, n = CompiledIsr(fw, engine="interp"), isr_tape(fw, True), 150
    y1, y2, pulse, timing = (v[:n] for v in run.inputs([recording]))
    x = fw._acquire_words(y1, y2, timing)
    count = np.arange(n) % fw.win.n_window + 1
    inputs = {"pulse": pulse, "delta": x["delta"], "y1": x["y1"], "y2": x["y2"],
              "inv_n": isr.inv[count - 1][:, None], "first": (count == 1)[:, None]}
    inputs = {k: inputs[k] for k in tape.input_spec}
    want = tape.run(inputs, engine="interp")
    with monkeypatch.context() as mp:
        FAULTS[fault](mp)
        got = IssTape(tape, c32_map()).run(inputs)
    differs = [k for k in want.outputs if not np.array_equal(got.outputs[k], want.outputs[k])]
    differs += [k for k in want.state if not np.array_equal(got.state[k], want.state[k])]
    assert bool(differs) == (fault != "none"), differs
