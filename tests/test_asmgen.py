"""The generated C3x assembly (firmware_model.asmgen) run on the instruction-set simulator gives
the tape interpreter's c3x results bit for bit: real kernels on many random inputs and states,
each operation alone against its c3x rule (dsp.trace.semantics, dsp.formats.c3x) on edge
values, and planted faults in the generated code caught."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from test_trace import _keyphasor_case, _rls_case, _svf_case, _zoo_case

from dsp.band import band_coeffs, band_design, band_step
from dsp.formats import c3x, make_arith
from dsp.orders import ORDERS_SIGNAL, order_lanes
from dsp.sonfin import quantize_network, sonfin_recall
from dsp.trace import semantics as sem
from dsp.trace.interp import compile_step
from dsp.trace.tracer import SIGNATURES
from firmware_model.asmgen import IssKernel, generate, regs, runner
from firmware_model.asmgen.ops import REFUSED
from firmware_model.isr_tapes import _HostIndex

from small_network import small_net

AR = make_arith("c3x")
M32 = 0xFFFFFFFF


def _mismatches(ck, inputs, state=None, iss=None):
    """Names (outputs, state, 'leaf') where the ISS run differs from the interpreter's."""
    want = ck.run(inputs, state, engine="interp")
    got, final, leaf = (iss or IssKernel(ck)).run(inputs, state)
    bad = [n for n, w in want.outputs.items() if not np.array_equal(np.asarray(w), got[n])]
    bad += [f"state {n}" for n, w in want.state.items()
            if not np.array_equal(np.asarray(w), final[n])]
    return bad + (["leaf"] if not np.array_equal(want.leaf, leaf) else [])


# ---- real kernels, random inputs and states ---------------------------------------------------
def _batch_words(rng, k, b, scale):
    """(k, b) words of normals, each stream at its own scale (1e-6 .. 1e6)."""
    return AR.encode(rng.normal(size=(k, b)) * scale[None, :])


def _scales(rng, b):
    return 10.0 ** rng.uniform(-6, 6, size=b)


@pytest.mark.parametrize("method", ["zoh", "foh"])
def test_svf_runs_bit_identically(method):
    step, spec, ispec, ins = _svf_case("c3x", 0, method)
    ck, rng = compile_step(step, "c3x", spec, ispec), np.random.default_rng(11)
    assert _mismatches(ck, ins) == []
    b = 8
    state = {n: AR.encode(rng.normal(size=b) * _scales(rng, b)) for n in spec}
    assert _mismatches(ck, {"u": _batch_words(rng, 200, b, _scales(rng, b))}, state) == []


def _rls_random(rng, spec, ispec, b=12, k=60):
    """RLS inputs and states that take the reset paths: (inputs, state)."""
    state = {n: AR.encode(rng.normal(size=b) * (30.0 if n.startswith("p") else 2.0))
             for n in spec if n not in ("resets", "bad")}
    return {n: _batch_words(rng, k, b, _scales(rng, b) ** 0.3) for n in ispec}, state


@pytest.mark.parametrize("form", ["conventional", "ud"])
def test_rls_runs_bit_identically_on_every_path(form):
    """Random psi, y and states (P not positive definite in some streams: bad denominators),
    trace_max small enough to reset: every path that can be taken is."""
    step, spec, ispec, ins = _rls_case("c3x", 0, 45.0, form)
    ck, rng = compile_step(step, "c3x", spec, ispec), np.random.default_rng(12)
    iss = IssKernel(ck)
    assert _mismatches(ck, ins, iss=iss) == []
    inputs, state = _rls_random(rng, spec, ispec)
    assert _mismatches(ck, inputs, state, iss) == []
    leaves = set(ck.run(inputs, state, engine="interp").leaf.ravel()) | \
        set(ck.run(ins, engine="interp").leaf.ravel())
    # conventional: path 3 (a bad denominator, then a trace reset) cannot be taken: the bad
    # denominator's reset leaves trace(P) = 4 p0 = 40 < trace_max = 45
    assert leaves == ({0, 1, 2} if form == "conventional" else {0, 1}), leaves


def test_keyphasor_runs_bit_identically():
    step, spec, ispec, ins = _keyphasor_case("c3x", 0)
    ck, rng = compile_step(step, "c3x", spec, ispec), np.random.default_rng(13)
    assert _mismatches(ck, ins) == []
    b, k = 6, 200
    pulse = rng.random((k, b)) < 0.2
    delta = AR.encode(np.where(pulse, rng.uniform(0, 1 / 200.0, (k, b)), 0.0))
    assert _mismatches(ck, {"pulse": pulse, "delta": delta}) == []


def test_elementary_routines_run_bit_identically():
    """recip, rsqrt, sqrt, sin, cos, exp as the c3x tracer expands them, FIX/FLOAT, overflow
    and underflow (the zoo of tests/test_trace.py), on wide random arguments."""
    step, spec, ispec, ins = _zoo_case("c3x", 3)
    ck, rng = compile_step(step, "c3x", spec, ispec), np.random.default_rng(14)
    assert _mismatches(ck, ins) == []
    a = rng.normal(size=(150, 4)) * np.array([1e-30, 1e-3, 3.0, 1e30])
    assert _mismatches(ck, {"a": AR.encode(a)}) == []


def _band_kernel():
    co = band_coeffs(band_design(200.0), ar=AR)

    def step(ar, s, x):
        (z1, z2), b = band_step([s["z1"], s["z2"]], x["x"], co, ar=ar)
        return {"z1": z1, "z2": z2}, {"b": b}
    return compile_step(step, "c3x", {n: ("word", AR.encode(0.0)) for n in ("z1", "z2")},
                        {"x": "word"})


def test_band_lane_runs_bit_identically():
    ck, rng = _band_kernel(), np.random.default_rng(15)
    b = 8
    state = {n: AR.encode(rng.normal(size=b) * _scales(rng, b)) for n in ("z1", "z2")}
    assert _mismatches(ck, {"x": _batch_words(rng, 200, b, _scales(rng, b))}, state) == []


ORDER_NAMES = ("y1", "y2", "o1", "o2", "phi", "half")


def _order_kernel():
    def step(ar, s, x):
        w = order_lanes(x["y1"], x["y2"], [x["o1"], x["o2"]], x["phi"], ar=ar,
                        orders=ORDERS_SIGNAL, residual=True, half=x["half"])
        return s, {f"l{j}": v for j, v in enumerate(w)}
    return compile_step(step, "c3x", {}, {n: "word" for n in ORDER_NAMES})


def _order_inputs(rng, k, b):
    ins = {n: _batch_words(rng, k, b, _scales(rng, b) ** 0.2) for n in ORDER_NAMES}
    ins["phi"] = AR.encode(rng.uniform(0, 2 * np.pi, (k, b)))
    ins["half"] = AR.encode(rng.uniform(0, 2 * np.pi, (k, b)))
    return ins


def test_order_lanes_run_bit_identically():
    """The signal model's order lanes (sin/cos of the keyphasor angle, the half order)."""
    ck, rng = _order_kernel(), np.random.default_rng(16)
    assert _mismatches(ck, _order_inputs(rng, 100, 4)) == []


def _sonfin_kernel(n, r, lt, rng):
    tab = quantize_network(AR, small_net(n, r, terms=5, lt=lt, seed=n), offset=rng.normal(size=n),
                           scale=1.0 + rng.random(n), asinh=True)

    def step(ar, s, x):
        out = sonfin_recall(_HostIndex(ar), tab, [x[f"x{j}"] for j in range(n)])
        return s, {f"s{o}": v for o, v in enumerate(out.scores)}
    return compile_step(step, "c3x", {}, {f"x{j}": "word" for j in range(n)})


@pytest.mark.parametrize("n, r, lt", [(3, 4, True), (5, 2, False)])
def test_sonfin_recall_runs_bit_identically(n, r, lt):
    """The recall's scores (asinh input scaling, exp memberships, the firing normalisation);
    its class index is host-side (firmware_model.isr_tapes)."""
    rng = np.random.default_rng(17 + n)
    ck, b = _sonfin_kernel(n, r, lt, rng), 3
    assert _mismatches(ck, {f"x{j}": _batch_words(rng, 60, b, _scales(rng, b) ** 0.3)
                            for j in range(n)}) == []


# ---- each operation alone, against its c3x rule ---------------------------------------------
ZERO = c3x.ZERO
EDGE_REGS = [ZERO, 0x80_12345678, c3x.SAT_POS, c3x.SAT_NEG, c3x.SAT_POS_SINGLE,
             0x81_00000000, 0x81_FFFFFFFF, 0x7E_7FFFFF80, 0x00_00000000, 0x00_80000000,
             0x00_000000FF, 0x00_00000080, 0x7F_7FFFFF80, 0x00_00000180, 0x00_FFFFFF80,
             0x00_7FFFFF80, 0x1E_40000000, 0x1F_C0000000, 0xE0_00000001, 0x01_80000000,
             0xFF_00000000]


def _regs(rng, n=40):
    """Edge register images and random ones (every exponent, every mantissa bit)."""
    rand = (rng.integers(0, 256, n) << 32) | rng.integers(0, 1 << 32, n)
    return [int(x) for x in EDGE_REGS] + [int(x) for x in rand]


EDGE_INTS = [0, 1, -1, 2, 3, 5, -5, 127, 128, -127, -128, 129, -129, 200, -300, 30, 31, -31,
             0x7FFF, -0x8000, 0x12345, -0x12345, (1 << 29) + 7, -(1 << 29) - 3]
FLOAT_INTS = EDGE_INTS + [0x7FFFFFFF, -0x80000000, 0x7FFFFF80, 0x00FFFFFF, 0x01000001]


def _rule(name, *x):
    """The interpreter's c3x branch for one op (dsp.trace.interp), from semantics.py and c3x."""
    ev = np.zeros(2, np.int64)
    rules = {
        "ADD": lambda a, b: sem.flagged(sem.c3x_arith(0, a, b), ev),
        "SUB": lambda a, b: sem.flagged(sem.c3x_arith(1, a, b), ev),
        "MUL": lambda a, b: sem.flagged(sem.c3x_arith(2, a, b), ev),
        "NEG": lambda a: c3x.negf_st(a)[0], "ABS": lambda a: c3x.absf_st(a)[0],
        "RND": lambda a: c3x.rnd_st(a)[0], "LOAD": lambda w: c3x.ldf_st(w)[0],
        "STORE": c3x.stf_k, "LT": lambda a, b: int(bool(c3x.cmpf_st(a, b) & c3x.ST_N)),
        "ISZERO": lambda a: int((a >> 32) & 0xFF == 0x80), "WHERE": sem.sel,
        "FIX": lambda a: sem.flagged(c3x.fix_st(a), ev),
        "FLOAT": lambda i: c3x.float_st(i)[0], "SPLIT": sem.split_c3x,
        "SCALE2": lambda a, n: sem.scale2_c3x(a, n, ev),
        "IAND": lambda i: i & 0xFF, "ASH 3": lambda i: i << 3, "ASH -2": lambda i: i >> 2,
        "ISUB": lambda i, j: i - j, "IADD": lambda i, j: i + j, "INEG": lambda i: -i,
        "BAND": lambda i, j: int(i != 0 and j != 0), "BOR": lambda i, j: int(i != 0 or j != 0),
        "BNOT": lambda i: int(i == 0),
    }
    r = rules[name](*x)
    return tuple(int(v) for v in r) if isinstance(r, tuple) else int(r)


def _op_case(name, rng):
    """(step, input spec, inputs {name: list}) of a one-op tape over edge operands."""
    regs, ints = _regs(rng), EDGE_INTS
    unary_v = {"NEG": AR.neg, "ABS": AR.abs, "RND": AR.rnd}
    if name in ("ADD", "SUB", "MUL", "LT"):
        pairs = list(itertools.product(regs, regs))
        meth = {"ADD": "add", "SUB": "sub", "MUL": "mul", "LT": "lt"}[name]
        return (lambda ar, s, x: (s, {"r": getattr(ar, meth)(x["a"], x["b"])}),
                {"a": "reg", "b": "reg"}, {"a": [p[0] for p in pairs], "b": [p[1] for p in pairs]})
    one_v = {"NEG": "neg", "ABS": "abs", "RND": "rnd", "ISZERO": "is_zero", "FIX": "fix",
             "STORE": "store"}
    if name in one_v or name in unary_v:
        return (lambda ar, s, x: (s, {"r": getattr(ar, one_v[name])(x["a"])}), {"a": "reg"},
                {"a": regs})
    if name == "LOAD":
        words = [w & M32 for w in regs] + [hi for hi in (r >> 8 for r in regs)]
        return (lambda ar, s, x: (s, {"r": ar.load(x["a"])}), {"a": "word"}, {"a": words})
    if name == "SPLIT":
        return (lambda ar, s, x: (s, dict(zip("me", ar.split_exp(x["a"])))), {"a": "reg"},
                {"a": regs})
    if name == "WHERE":
        trip = [(c, a, b) for c in (0, 1, -7) for a, b in zip(regs, regs[::-1])]
        return (lambda ar, s, x: (s, {"r": ar.where(x["c"], x["a"], x["b"])}),
                {"c": "int", "a": "reg", "b": "reg"},
                {k: [t[j] for t in trip] for j, k in enumerate("cab")})
    if name == "FLOAT":
        return (lambda ar, s, x: (s, {"r": ar.float_(x["i"])}), {"i": "int"}, {"i": FLOAT_INTS})
    if name == "SCALE2":
        pairs = list(itertools.product(regs[:30], FLOAT_INTS))
        return (lambda ar, s, x: (s, {"r": ar.scale2(x["a"], x["n"])}), {"a": "reg", "n": "int"},
                {"a": [p[0] for p in pairs], "n": [p[1] for p in pairs]})
    small = [i for i in ints if abs(i) < 1 << 28]
    int1 = {"IAND": lambda ar, i: ar.iand(i, 0xFF), "ASH 3": lambda ar, i: ar.ash(i, 3),
            "ASH -2": lambda ar, i: ar.ash(i, -2), "INEG": lambda ar, i: ar.ineg(i),
            "BNOT": lambda ar, i: np.logical_not(i)}
    if name in int1:
        return (lambda ar, s, x: (s, {"r": int1[name](ar, x["i"])}), {"i": "int"}, {"i": small})
    int2 = {"ISUB": lambda ar, i, j: ar.isub(i, j), "IADD": lambda ar, i, j: i + j,
            "BAND": lambda ar, i, j: i & j, "BOR": lambda ar, i, j: i | j}
    pairs = list(itertools.product(small, small))
    return (lambda ar, s, x: (s, {"r": int2[name](ar, x["i"], x["j"])}), {"i": "int", "j": "int"},
            {"i": [p[0] for p in pairs], "j": [p[1] for p in pairs]})


OP_CASES = ["ADD", "SUB", "MUL", "NEG", "ABS", "RND", "LOAD", "STORE", "LT", "ISZERO", "WHERE",
            "FIX", "FLOAT", "SPLIT", "SCALE2", "IAND", "ASH 3", "ASH -2", "ISUB", "IADD", "INEG",
            "BAND", "BOR", "BNOT"]


@pytest.mark.parametrize("name", OP_CASES)
def test_each_op_against_its_c3x_rule(name):
    step, ispec, ins = _op_case(name, np.random.default_rng(hash(name) % 1000))
    ck = compile_step(step, "c3x", {}, ispec)
    op = name.split()[0]
    assert op in {n for n in (list(SIGNATURES)[r[0]] for r in ck.tape)}, "the op is traced"
    sem.jit()
    got, _, _ = IssKernel(ck).run({n: np.array(v, np.int64) for n, v in ins.items()})
    args = list(zip(*(ins[n] for n in ispec)))
    want = [_rule(name, *a) for a in args]
    if name == "SPLIT":
        got = list(zip((int(x) for x in got["m"]), (int(x) for x in got["e"])))
    else:
        got = [int(x) for x in got["r"]]
    bad = [(a, w, g) for a, w, g in zip(args, want, got) if w != g]
    assert not bad, f"{len(bad)} of {len(args)} differ, first {bad[:3]}"
    assert _mismatches(ck, {n: np.array(v, np.int64) for n, v in ins.items()}) == []


def test_every_opcode_is_generated_or_refused():
    covered = {c.split()[0] for c in OP_CASES} | {"GUARD", "END"} | set(REFUSED)
    assert covered == set(SIGNATURES)


def test_an_elementary_opcode_is_refused_and_float64_too():
    ck = compile_step(lambda ar, s, x: (s, {"r": ar.recip(ar.load(x["a"]))}), "float64", {},
                      {"a": "word"})
    with pytest.raises(ValueError, match="c3x code only"):
        generate(ck)


# ---- planted faults ---------------------------------------------------------------------------
FAULTS = {                                  # (pattern, replacement) of re.sub, every match
    "SUBF3 operands swapped": (r"SUBF3 (R\d), (R\d), ", r"SUBF3 \2, \1, "),
    "RND dropped": (r"\bRND (R\d), ", r"LDF \1, "),
    "STORE's hi word left stale": (r"LSH -8, R\d", "NOP"),
    "SPLIT's mantissa keeps the exponent": (r"XOR (@D\+\d+), (R\d)", r"LDI \1, \2"),
    "SCALE2 saturation dropped": (r"LDFGT R\d, R\d", "NOP"),
}


def _stored_then_read():
    """A STORE whose word an ADD reads as a register, under a select: its hi word is read."""
    rng = np.random.default_rng(0)
    regs = _regs(rng)
    trip = [(c, a, b) for c in (0, 1) for a, b in zip(regs, regs[::-1])]
    step = lambda ar, s, x: (s, {"r": ar.where(x["c"], ar.add(ar.store(x["a"]), x["b"]),  # noqa
                                              x["b"])})
    ck = compile_step(step, "c3x", {}, {"c": "int", "a": "reg", "b": "reg"})
    return ck, {k: np.array([t[j] for t in trip], np.int64) for j, k in enumerate("cab")}


@pytest.mark.parametrize("fault", FAULTS)
def test_a_planted_fault_is_caught(fault, monkeypatch):
    old, new = FAULTS[fault]

    def planted(kernel):
        asm = generate(kernel)
        assert re.search(old, asm.source)
        asm.source = re.sub(old, new, asm.source)
        return asm
    monkeypatch.setattr(runner, "generate", planted)
    step, spec, ispec, ins = _rls_case("c3x", 0, 45.0)
    ck = compile_step(step, "c3x", spec, ispec)
    bad = _mismatches(ck, ins)
    if fault == "SCALE2 saturation dropped":      # no kernel scales past 2**127: the op test
        assert bad == []
        step, ispec, ins = _op_case("SCALE2", np.random.default_rng(0))
        ck = compile_step(step, "c3x", {}, ispec)
        bad = _mismatches(ck, {n: np.array(v, np.int64) for n, v in ins.items()})
    if fault == "STORE's hi word left stale":     # the RLS kernel reads no stored word's hi
        assert bad == []
        bad = _mismatches(*_stored_then_read())
    assert bad, fault


ALLOCATOR_FAULTS = {
    # a live value evicted without its STF/STI: the allocator believes it is in its words
    "eviction without the store": ("_evict", lambda self, k, r: self.stale.discard(
        self.held[r]) or self._unbind(self.held[r]) or []),
}


@pytest.mark.parametrize("fault", ALLOCATOR_FAULTS)
def test_a_planted_allocator_fault_is_caught(fault, monkeypatch):
    """A fault in the register allocation, caught by a kernel's bit-identity check."""
    name, planted = ALLOCATOR_FAULTS[fault]
    monkeypatch.setattr(regs.Registers, name, planted)
    step, spec, ispec, ins = _keyphasor_case("c3x", 0)     # it evicts live values
    assert _mismatches(compile_step(step, "c3x", spec, ispec), ins), fault
