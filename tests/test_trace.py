"""The compiled fast path (dsp.trace.tracer, dsp.trace.interp, dsp.trace.codegen,
dsp.trace.compiled_chain) against the counting path: bit-identical words, identical per-stream
counts and events."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from dsp import chain
from dsp.formats import make_arith
from dsp.keyphasor import KeyphasorState, keyphasor_init, keyphasor_step
from dsp.rls import rls_init, rls_step
from dsp.svf import svf_coeffs, svf_design, svf_init, svf_step
from dsp.trace import compiled_chain
from dsp.trace.interp import compile_step
from dsp.trace.tracer import TraceError

FORMATS = ("c3x", "float64", "ieee32")
ENGINES = ("interp",)          # the generated engine: test_codegen_matches_counting_path
K = 240


def _same(a, b) -> bool:
    return np.asarray(a).dtype == np.asarray(b).dtype and np.array_equal(a, b)


def _counting(step, fmt, state_spec, inputs):
    """Run ``step`` on the counting path one sample at a time: (outputs, state, counts, events)."""
    ar = make_arith(fmt)
    state = {n: w for n, (_, w) in state_spec.items()}
    outs = []
    for k in range(len(next(iter(inputs.values())))):
        state, out = step(ar, state, {n: v[k] for n, v in inputs.items()})
        outs.append(out)
    return ({n: np.array([o[n] for o in outs]) for n in outs[0]}, state, ar.counts, ar.events)


def _check(fmt, step, state_spec, input_spec, inputs, engines=ENGINES):
    ref_out, ref_state, ref_counts, ref_events = _counting(step, fmt, state_spec, inputs)
    ck = compile_step(step, fmt, state_spec, input_spec)
    for engine in engines:
        res = ck.run(inputs, engine=engine)
        for n, want in ref_out.items():
            assert _same(want, res.outputs[n]), (engine, n)
        for n, want in ref_state.items():
            assert np.array_equal(want, res.state[n]), (engine, n)
        assert res.counts() == ref_counts, engine
        assert res.events == ref_events, engine
    return ck, res


# ---- kernels as steps ------------------------------------------------------------------------
def _svf_case(fmt, seed, method="zoh"):
    ar = make_arith(fmt)
    co = svf_coeffs(svf_design(order=4, cutoff=2 * np.pi * 30, fs=200.0, method=method), ar=ar)
    spec = {f"x{j}": ("word", w) for j, w in enumerate(svf_init(co, ar=ar))}

    def step(ar, s, x):
        new, out = svf_step([s[f"x{j}"] for j in range(4)], ar.load(x["u"]), co, ar=ar)
        return {f"x{j}": w for j, w in enumerate(new)}, {f"y{j}": w for j, w in enumerate(out)}
    u = np.random.default_rng(seed).normal(size=K)
    return step, spec, {"u": "word"}, {"u": ar.encode(u)}


def _rls_case(fmt, seed, trace_max, form="conventional"):
    ar, d = make_arith(fmt), 4
    st0 = rls_init(d, p0=10.0, ar=ar, form=form)
    spec = {f"t{j}": ("word", w) for j, w in enumerate(st0.theta)}
    spec.update({f"p{j}": ("word", w) for j, w in enumerate(st0.p)})
    spec.update(resets=("int", 0), bad=("int", 0))

    def step(ar, s, x):
        st = type(st0)([s[f"t{j}"] for j in range(d)], [s[f"p{j}"] for j in range(len(st0.p))],
                       st0.p0, (), s["resets"], s["bad"], st0.form)
        st, eps = rls_step(st, [x[f"psi{j}"] for j in range(d)], x["y"], ar=ar,
                           lam=0.99 if trace_max is None else 0.9, trace_max=trace_max)
        new = {f"t{j}": w for j, w in enumerate(st.theta)}
        new.update({f"p{j}": w for j, w in enumerate(st.p)})
        new.update(resets=st.resets, bad=st.bad_denominators)
        return new, {"eps": eps, **{f"theta{j}": w for j, w in enumerate(st.theta)}}
    rng = np.random.default_rng(seed)
    psi, theta = rng.normal(size=(K, d)), np.array([0.5, -1.0, 2.0, 0.25])
    psi[80:200] *= 1e-3                       # no excitation: P winds up to trace_max
    y = psi @ theta + 0.01 * rng.normal(size=K)
    inputs = {f"psi{j}": ar.encode(psi[:, j]) for j in range(d)}
    inputs["y"] = ar.encode(y)
    return step, spec, {n: "word" for n in inputs}, inputs


def _keyphasor_case(fmt, seed):
    ar, fs = make_arith(fmt), 200.0
    st0 = keyphasor_init(ar=ar)
    fields = compiled_chain.KEYPHASOR_WORDS

    def step(ar, s, x):
        st, phi, dphi, ddphi, valid, lost = keyphasor_step(
            KeyphasorState(*(s[f] for f in fields)), x["pulse"], x["delta"], fs=fs, ar=ar)
        return ({f: getattr(st, f) for f in fields},
                {"phi": phi, "dphi": dphi, "ddphi": ddphi, "valid": valid, "lost": lost})
    rng = np.random.default_rng(seed)
    pulse = rng.random(K) < 0.12
    pulse[100:140] = False                                           # a dropout
    delta = np.where(pulse, rng.uniform(0, 1 / fs, K), 0.0)
    return (step, {f: ("word", getattr(st0, f)) for f in fields},
            {"pulse": "bool", "delta": "word"}, {"pulse": pulse, "delta": ar.encode(delta)})


def _zoo_case(fmt, seed):
    """Every elementary routine, FIX/FLOAT and extreme operands (overflow, underflow events)."""
    ar = make_arith(fmt)

    def step(ar, s, x):
        a = ar.load(x["a"])
        big = ar.mul(a, ar.const(1e36))
        outs = {"recip": ar.recip(a), "rsqrt": ar.rsqrt(ar.abs(a)), "sqrt": ar.sqrt(ar.abs(a)),
                "sin": ar.sin(a), "cos": ar.cos(a), "sq": ar.store(ar.mul(big, big)),
                "tiny": ar.store(ar.mul(ar.mul(a, ar.const(1e-30)), ar.const(1e-20))),
                "fix": ar.fix(ar.mul(a, ar.const(1e8))), "float": ar.float_(ar.fix(a)),
                "zero": ar.is_zero(ar.sub(a, a)), "acc": ar.add(ar.load(s["acc"]), a)}
        if fmt != "float64":
            outs["exp"] = ar.exp(ar.mul(a, ar.const(45.0)))
        return {"acc": ar.store(outs["acc"])}, outs
    a = np.random.default_rng(seed).normal(scale=3.0, size=K)
    a[:4] = [0.0, 1e-3, -50.0, 7.0]
    return step, {"acc": ("word", ar.encode(0.0))}, {"a": "word"}, {"a": ar.encode(a)}


# ---- kernel tests ---------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("seed", [0, 1])
def test_svf_bits_counts(fmt, seed):
    _check(fmt, *_svf_case(fmt, seed, method="foh" if seed else "zoh"))


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("trace_max", [None, 45.0])
@pytest.mark.parametrize("form", ["conventional", "ud"])
def test_rls_bits_counts_including_reset_path(fmt, seed, trace_max, form):
    ck, _ = _check(fmt, *_rls_case(fmt, seed, trace_max, form))
    guards = 2 if form == "conventional" else 1      # the bad-denominator guard: conventional only
    assert len(ck.paths) == (1 if trace_max is None else 2) * guards


@pytest.mark.parametrize("form", ["conventional", "ud"])
def test_rls_reset_path_really_runs(form):
    step, spec, ins_spec, inputs = _rls_case("c3x", 0, 45.0, form)
    res = compile_step(step, "c3x", spec, ins_spec).run(inputs, engine="interp")
    assert 0 < res.state["resets"] < K // 2 and res.leaf_runs[0, 0] > K // 2


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("seed", [0, 1])
def test_keyphasor_bits_counts(fmt, seed):
    _check(fmt, *_keyphasor_case(fmt, seed))


@pytest.mark.parametrize("fmt", FORMATS)
def test_elementary_and_events(fmt):
    _, res = _check(fmt, *_zoo_case(fmt, 3))
    assert res.events["overflow"] > 0
    assert res.events["underflow"] > 0 or fmt != "c3x"


@pytest.mark.parametrize("case, fmt", [
    ("svf", "c3x"), ("svf", "float64"), ("svf", "ieee32"), ("rls", "c3x"), ("rls", "ieee32"),
    ("rls_ud", "c3x"),
    ("keyphasor", "c3x"), ("zoo", "c3x"), ("zoo", "ieee32")])
def test_codegen_matches_counting_path(case, fmt):
    """The generated straight-line engine (compiled once per tape, cached on disk)."""
    make = {"svf": lambda: _svf_case(fmt, 0), "rls": lambda: _rls_case(fmt, 0, 45.0),
            "rls_ud": lambda: _rls_case(fmt, 0, 45.0, "ud"),
            "keyphasor": lambda: _keyphasor_case(fmt, 0), "zoo": lambda: _zoo_case(fmt, 3)}
    _check(fmt, *make[case](), engines=("codegen", "interp"))


@pytest.mark.parametrize("engine", ["interp", "codegen"])
def test_sections_price_each_kernel_and_restart_is_free(engine):
    """A fused step of two kernels (an SVF, then an RLS that takes its reset path on some
    samples) and an accumulator restarted at marked samples: each path's per-section counts,
    summed over the samples by the path each took, equal the counting path's counts of that
    kernel alone; ``restart`` adds no count and restarts exactly where marked (oracle: the
    segment-wise cumulative sum, numpy)."""
    fmt = "float64"
    svf_step_, svf_spec, _, svf_in = _svf_case(fmt, 0)
    rls_step_, rls_spec, _, rls_in = _rls_case(fmt, 0, 45.0)
    first = np.zeros(K, bool)
    first[[0, 37, 100, 101, 200]] = True
    zero = make_arith(fmt).encode(0.0)

    def step(ar, s, x):
        ar.section("svf")
        sv, out = svf_step_(ar, {n: s[n] for n in svf_spec}, {"u": x["u"]})
        ar.section("rls")
        rs, _ = rls_step_(ar, {n: s[n] for n in rls_spec}, {n: x[n] for n in rls_in})
        ar.section("acc")
        acc = ar.store(ar.add(ar.load(ar.restart(x["first"], s["acc"], zero)), ar.load(x["u"])))
        return {**sv, **rs, "acc": acc}, {"acc": acc}
    spec = {**svf_spec, **rls_spec, "acc": ("word", zero)}
    ck = compile_step(step, fmt, spec,
                      {"u": "word", "first": "bool", **{n: "word" for n in rls_in}})
    res = ck.run({"u": svf_in["u"], "first": first, **rls_in}, engine=engine)
    assert len(ck.paths) == 4 and len(np.unique(res.leaf)) > 1       # resets taken
    for name, (kstep, kspec, kin) in {"svf": (svf_step_, svf_spec, svf_in),
                                      "rls": (rls_step_, rls_spec, rls_in)}.items():
        want = _counting(kstep, fmt, kspec, kin)[2]
        got = sum((Counter(ck.section_counts[leaf][name]) for leaf in res.leaf), Counter())
        assert got == want, name
    acc_counts = ck.section_counts[0]["acc"]
    assert acc_counts == Counter({"LDF": 2, "ADDF": 1, "STF": 1})      # the restart: nothing
    u = np.asarray(svf_in["u"], dtype=np.float64)
    segments = np.split(u, np.flatnonzero(first)[1:])
    assert np.array_equal(res.outputs["acc"], np.concatenate([np.cumsum(g) for g in segments]))


def test_batch_streams_match_single_streams():
    step, spec, ins_spec, inputs = _rls_case("c3x", 0, 45.0)
    ck = compile_step(step, "c3x", spec, ins_spec)
    batch = {n: np.stack([v, v[::-1]], 1) for n, v in inputs.items()}
    res = ck.run(batch, engine="interp")
    for b in range(2):
        one = ck.run({n: v[:, b] for n, v in batch.items()}, engine="interp")
        assert all(np.array_equal(res.outputs[n][:, b], one.outputs[n]) for n in one.outputs)
        assert res.counts(b) == one.counts()


# ---- the chains (the interpreter: the generated CT code compiles for minutes once) ----------
def _record(seed, n=K, batch=()):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 200.0
    f = 45.0 + rng.uniform(-5, 5) + 0.5 * t
    phi = np.mod(2 * np.pi * np.cumsum(f) / 200.0, 2 * np.pi)
    shape = (n,) + batch
    noise = rng.normal(scale=0.01, size=(2,) + shape)
    rec = {"y1": 0.3 * np.cos(phi + 0.6)[(...,) + (None,) * len(batch)] + noise[0],
           "y2": 0.3 * np.sin(phi + 0.6)[(...,) + (None,) * len(batch)] + noise[1],
           "phi": phi, "dphi": 2 * np.pi * f, "ddphi": np.full(n, np.pi)}
    return {k: np.broadcast_to(v[(...,) + (None,) * (len(shape) - v.ndim)], shape).copy()
            for k, v in rec.items()}


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("model", ["ct", "dt"])
@pytest.mark.parametrize("seed", [0, 1])
def test_chain_bits_counts(fmt, model, seed):
    form = ("conventional", "ud")[seed]
    if model == "ct":
        cfg = chain.CtConfig(cutoff=2 * np.pi * 30, p0=10.0, lam=0.995,
                             speed_unit=2 * np.pi * 100, rls_form=form)
        slow, fast = chain.ct_run, compiled_chain.ct_run
    else:
        cfg = chain.DtConfig(p0=10.0, lam=0.995, speed_unit=2 * np.pi * 100,
                             forcing="literal" if seed else "unbalance", rls_form=form,
                             forcing_lags=bool(seed))
        slow, fast = chain.dt_run, compiled_chain.dt_run
    rec = _record(seed)
    a1, a2 = make_arith(fmt), make_arith(fmt)
    st1, th1 = slow(rec, cfg, ar=a1)
    st2, th2 = fast(rec, cfg, ar=a2, engine="interp")
    assert np.array_equal(th1, th2)
    assert a1.counts == a2.counts and a1.events == a2.events
    for r1, r2 in zip(st1["rls"], st2["rls"]):
        assert np.array_equal(r1.p, r2.p) and np.array_equal(r1.theta, r2.theta)


def test_chain_batch_equals_streams():
    cfg = chain.DtConfig(p0=10.0, lam=0.995)
    rec = _record(2, n=120, batch=(3,))
    _, th = compiled_chain.dt_run(rec, cfg, ar=make_arith("c3x"), engine="interp")
    _, th0 = chain.dt_run({k: v[:, 1] for k, v in rec.items()}, cfg, ar=make_arith("c3x"))
    assert np.array_equal(th[..., 1], th0)


@pytest.mark.parametrize("fmt", FORMATS)
def test_keyphasor_run_matches(fmt):
    from dsp.keyphasor import keyphasor_run
    _, _, _, inputs = _keyphasor_case(fmt, 5)
    pulse, delta = inputs["pulse"], make_arith(fmt).decode(inputs["delta"])
    want = keyphasor_run(pulse, delta, fs=200.0, ar=make_arith(fmt))
    got = compiled_chain.keyphasor_run(pulse, delta, fs=200.0, ar=make_arith(fmt), engine="interp")
    assert all(np.array_equal(want[k], got[k]) for k in want)


# ---- what tracing refuses --------------------------------------------------------------------
def test_c3x_codegen_restarts_from_the_cleared_word():
    """The generated c3x code keeps each value unpacked (mantissa, exponent); a restart selects
    between a state word and the cleared word, a constant it must read as a word (read as a
    register, 0x80000000 is -2.0: this function's first draft did, and only the firmware's
    window lanes showed it)."""
    ar = make_arith("c3x")
    zero = ar.encode(0.0)
    first = np.zeros(K, bool)
    first[[0, 50, 51, 199]] = True
    u = ar.encode(np.random.default_rng(7).normal(size=K))

    def step(ar, s, x):
        acc = ar.store(ar.add(ar.load(ar.restart(x["first"], s["acc"], zero)), ar.load(x["u"])))
        return {"acc": acc}, {"acc": acc}
    ck = compile_step(step, "c3x", {"acc": ("word", zero)}, {"u": "word", "first": "bool"})
    res, want = (ck.run({"u": u, "first": first}, engine=e) for e in ("codegen", "interp"))
    assert _same(res.outputs["acc"], want.outputs["acc"]) and res.events == want.events
    starts = np.flatnonzero(first)
    sums = np.concatenate([np.cumsum(g) for g in np.split(ar.decode(u), starts[1:])])
    assert np.allclose(ar.decode(res.outputs["acc"]), sums, rtol=0, atol=1e-5 * K)


def test_c3x_codegen_refuses_a_register_loaded_as_a_word():
    """The unpacked form relies on the tracer's rule that LDF reads memory words: a tape that
    loads a register is refused, not run with other bits than the interpreter's."""
    from dsp.trace.codegen import source

    def step(ar, s, x):
        v = ar.load(x["a"])
        return s, {"r": ar.load(ar.add(v, v))}
    with pytest.raises(ValueError, match="is a register where the op reads a word"):
        source(compile_step(step, "c3x", {}, {"a": "word"}))


def test_python_branch_on_data_is_caught():
    def step(ar, s, x):
        v = ar.load(x["a"])
        return s, {"r": ar.neg(v) if ar.lt(v, ar.const(0.0)) else v}
    with pytest.raises(TraceError, match="branched in Python"):
        compile_step(step, "c3x", {}, {"a": "word"})


def test_numpy_on_values_is_caught():
    def step(ar, s, x):
        return s, {"r": np.sqrt(ar.load(x["a"]))}
    with pytest.raises(TraceError, match="sqrt"):
        compile_step(step, "float64", {}, {"a": "word"})


def test_unsupported_format_and_float64_exp():
    with pytest.raises(TraceError, match="format"):
        compile_step(lambda ar, s, x: (s, {}), "q8.24", {}, {"a": "word"})
    for op in ("exp", "log", "asinh"):             # float64's numpy routines: no executor
        with pytest.raises(TraceError, match=op.upper()):
            compile_step(lambda ar, s, x: (s, {"e": getattr(ar, op)(ar.load(x["a"]))}),
                         "float64", {}, {"a": "word"})


def test_a_primitive_the_tracer_does_not_know_is_refused():
    from dsp.formats.c3x_arith import C3xArith

    class Extended(C3xArith):
        def fma(self, a, b, c):
            return self.add(self.mul(a, b), c)
    with pytest.raises(TraceError, match="fma has no opcode"):
        compile_step(lambda ar, s, x: (s, {}), Extended(), {}, {"a": "word"})


# ---- the tape cache --------------------------------------------------------------------------
def test_editing_the_interpreter_recompiles_no_tape(monkeypatch):
    """Generated tapes are keyed by their own source, which names the hash of what it calls:
    dsp/formats/c3x.py and dsp/trace/semantics.py.  An edit to either changes every tape's
    source (a recompile); an edit to the interpreter (its thread pool, say) changes none.  The
    edit is planted by appending to the bytes the key reads."""
    import importlib
    from pathlib import Path

    from dsp.formats import c3x
    from dsp.trace import codegen, interp, semantics
    ck = compile_step(lambda ar, s, x: ({"a": ar.store(ar.add(ar.load(s["a"]), x["u"]))}, {}),
                      "c3x", {"a": ("word", make_arith("c3x").encode(0.0))}, {"u": "reg"})
    before = codegen.source(ck)
    assert "dsp.trace.interp" not in before and codegen._DEPS in before
    real = Path.read_bytes
    try:
        for module, recompiles in ((interp, False), (semantics, True), (c3x, True)):
            edited = str(Path(module.__file__))
            monkeypatch.setattr(Path, "read_bytes", lambda self, edited=edited: real(self) + (
                b"\n# an edit\n" if str(self) == edited else b""))
            importlib.reload(codegen)
            assert (codegen.source(ck) != before) == recompiles, module.__name__
    finally:
        monkeypatch.undo()
        importlib.reload(codegen)
    assert codegen.source(ck) == before
