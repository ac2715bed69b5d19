"""Size and speed of the generated kernels (firmware_model.asmgen): the register-allocated
code's words against the naive code's (docs/asmgen.md "Sizes"), and the ISS cycles each kernel
takes a sample (Machine.cycles), reported."""

from __future__ import annotations

import numpy as np
import pytest
from test_asmgen import AR, _band_kernel, _order_inputs, _order_kernel, _sonfin_kernel
from test_trace import _keyphasor_case, _rls_case, _svf_case, _zoo_case

from dsp.trace.interp import compile_step
from firmware_model.asmgen import IssKernel

SAMPLES = 20


def _traced(case):
    step, spec, ispec, ins = case
    return compile_step(step, "c3x", spec, ispec), {n: v[:SAMPLES] for n, v in ins.items()}


def _words(names, rng):
    return {n: AR.encode(rng.normal(size=SAMPLES)) for n in names}


def _sonfin(n, r, lt):
    rng = np.random.default_rng(17 + n)
    ck = _sonfin_kernel(n, r, lt, rng)
    return ck, _words(ck.input_spec, rng)


KERNELS = {
    "svf zoh": lambda: _traced(_svf_case("c3x", 0, "zoh")),
    "svf foh": lambda: _traced(_svf_case("c3x", 0, "foh")),
    "rls conventional": lambda: _traced(_rls_case("c3x", 0, 45.0)),
    "rls ud": lambda: _traced(_rls_case("c3x", 0, 45.0, "ud")),
    "keyphasor": lambda: _traced(_keyphasor_case("c3x", 0)),
    "elementary zoo": lambda: _traced(_zoo_case("c3x", 3)),
    "band lane": lambda: (_band_kernel(), _words(("x",), np.random.default_rng(15))),
    "order lanes": lambda: (_order_kernel(), {
        n: v[:, 0] for n, v in _order_inputs(np.random.default_rng(16), SAMPLES, 1).items()}),
    "sonfin 3x4": lambda: _sonfin(3, 4, True),
    "sonfin 5x2": lambda: _sonfin(5, 2, False),
}


# code words of the naive generator (every row loading its operands and storing its result:
# docs/asmgen.md "Sizes", before the register allocation)
NAIVE_WORDS = {"svf zoh": 363, "svf foh": 667, "rls conventional": 2602, "rls ud": 1936,
               "keyphasor": 663, "elementary zoo": 1351, "band lane": 75, "order lanes": 1732,
               "sonfin 3x4": 3492, "sonfin 5x2": 3755}
# measured: 70, 76, 66, 68, 57, 68, 63, 62, 74, 73 % smaller (keyphasor the least, 56.9 %)
SMALLER = 0.54


@pytest.mark.parametrize("name", KERNELS)
def test_code_size_and_cycles(name, capsys):
    """The allocated code at least SMALLER below the naive code's words; the cycles a sample
    (the first SAMPLES of the kernel's inputs, the data on chip when it fits) reported."""
    ck, inputs = KERNELS[name]()
    iss = IssKernel(ck)
    iss.run(inputs)
    cycles = np.mean(iss.cycles)
    with capsys.disabled():
        print(f"\n{name}: {iss.asm.code_words} code words, {iss.asm.data_words} data words, "
              f"{cycles:.0f} cycles a sample ({np.mean(iss.instructions):.0f} instructions)")
    assert cycles > 0
    assert iss.asm.code_words <= (1 - SMALLER) * NAIVE_WORDS[name], name
