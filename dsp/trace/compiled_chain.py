"""Compiled runners of the feature chain: the same kernels, traced once, run by dsp.trace.interp.

Drop-in counterparts of ``dsp.chain.ct_run`` / ``dt_run`` and ``dsp.keyphasor.keyphasor_run``
with the same arguments and results: the step that runs is ``dsp.chain.ct_step`` (or
``dt_step``, ``keyphasor_step``) itself, traced by :class:`dsp.trace.tracer.TracingArith` and
executed by the compiled interpreter, so the words are bit-identical to the counting path's
(tests/test_trace.py holds them together).  Formats: c3x, float64, ieee32 (others raise TraceError).

Accounting: ``ar.events`` grows by every stream's events, as on the counting path.  ``ar.counts``
grows by the instruction mix of the stream that executed the most instructions; for one stream
that is exactly the counting path's mix (for a batch the counting path charges a rare branch --
an RLS reset -- whenever any stream takes it, so it can charge more).

Kernels are compiled once per (configuration, format) and cached in this process.
"""

from __future__ import annotations

from dataclasses import fields
from functools import lru_cache

import numpy as np

from dsp import chain
from dsp import rotor_models as rm
from dsp.formats import make_arith
from dsp.formats.base import Arith
from dsp.keyphasor import KeyphasorState, half_angle, keyphasor_init, keyphasor_step
from dsp.rls import RlsState
from dsp.trace.interp import CompiledKernel, RunResult, compile_step

__all__ = ["ct_kernel", "dt_kernel", "chain_words", "chain_spec", "chain_rebuild",
           "chain_state", "keyphasor_kernel", "keyphasor_traced", "keyphasor_spec",
           "KEYPHASOR_WORDS", "ct_run", "dt_run", "keyphasor_run"]

_SVF_KEYS = ("y1", "y2", "uc", "us")
_INPUTS = {n: "word" for n in ("y1", "y2", "phi", "dphi", "ddphi")}
_KP_FIELDS = tuple(f.name for f in fields(KeyphasorState))
KEYPHASOR_WORDS = _KP_FIELDS
"""The keyphasor kernel's state names (the fields of dsp.keyphasor.KeyphasorState)."""


# ---- state <-> flat named words ------------------------------------------------------------
def _rls_flat(i: int, r: RlsState) -> dict:
    out = {f"rls{i}.theta{j}": w for j, w in enumerate(r.theta)}
    out.update({f"rls{i}.p{j}": w for j, w in enumerate(r.p)})
    out[f"rls{i}.resets"], out[f"rls{i}.bad"] = r.resets, r.bad_denominators
    return out


def _rls_from(s: dict, i: int, r: RlsState) -> RlsState:
    return RlsState([s[f"rls{i}.theta{j}"] for j in range(len(r.theta))],
                    [s[f"rls{i}.p{j}"] for j in range(len(r.p))], r.p0, r.batch,
                    s[f"rls{i}.resets"], s[f"rls{i}.bad"], r.form)


def _spec(flat: dict) -> dict:
    return {n: ("int" if n.endswith((".resets", ".bad")) else "word", w) for n, w in flat.items()}


def _theta(st: dict) -> dict:
    """The step's outputs: theta{i}.{j} and the a-priori errors eps{i} of both RLS."""
    out = {f"theta{i}.{j}": w for i, r in enumerate(st["rls"]) for j, w in enumerate(r.theta)}
    out.update({f"eps{i}": w for i, w in enumerate(st["eps"])})
    return out


def _ct_flat(st: dict) -> dict:
    out = {f"svf.{k}.{j}": w for k in _SVF_KEYS for j, w in enumerate(st["svf"][k])}
    for i, r in enumerate(st["rls"]):
        out.update(_rls_flat(i, r))
    return out


def _ct_from(s: dict, st0: dict) -> dict:
    order = st0["cfg"].order
    return {"cfg": st0["cfg"], "coeffs": st0["coeffs"],
            "svf": {k: [s[f"svf.{k}.{j}"] for j in range(order)] for k in _SVF_KEYS},
            "rls": [_rls_from(s, i, r) for i, r in enumerate(st0["rls"])]}


def _dt_flat(st: dict) -> dict:
    out = {f"lag.{k}": w for k, w in st["lags"].items()}
    for i, r in enumerate(st["rls"]):
        out.update(_rls_flat(i, r))
    return out


def _dt_from(s: dict, st0: dict) -> dict:
    return {"cfg": st0["cfg"], "lags": {k: s[f"lag.{k}"] for k in st0["lags"]},
            "rls": [_rls_from(s, i, r) for i, r in enumerate(st0["rls"])]}


# ---- compiled kernels ------------------------------------------------------------------------
@lru_cache(maxsize=32)
def ct_kernel(cfg: chain.CtConfig, fmt: str) -> CompiledKernel:
    """The CT chain step (dsp.chain.ct_step) compiled for ``fmt``; outputs theta{i}.{j}, eps{i}."""
    return _chain_kernel(cfg, fmt, chain.ct_init, chain.ct_step, _ct_flat, _ct_from)


@lru_cache(maxsize=32)
def dt_kernel(cfg: chain.DtConfig, fmt: str) -> CompiledKernel:
    """The DT chain step (dsp.chain.dt_step) compiled for ``fmt``; outputs theta{i}.{j}, eps{i}."""
    return _chain_kernel(cfg, fmt, chain.dt_init, chain.dt_step, _dt_flat, _dt_from)


def _chain_kernel(cfg, fmt: str, init, chain_step, flat, rebuild) -> CompiledKernel:
    """Trace one chain step: the state flattened to named words, theta words as outputs."""
    st0 = init(cfg, ar=make_arith(fmt))

    def step(ar, s, x):
        st = chain_step(rebuild(s, st0), x, ar=ar)
        return flat(st), _theta(st)
    return compile_step(step, fmt, _spec(flat(st0)), _INPUTS)


def chain_words(st: dict) -> dict:
    """A chain state (dsp.chain ct_init / dt_init) as the compiled kernel's named state."""
    return (_ct_flat if "svf" in st else _dt_flat)(st)


def chain_spec(st: dict) -> dict:
    """The state spec (dsp.trace.interp.compile_step) of a chain state's named words."""
    return _spec(chain_words(st))


def chain_rebuild(words: dict, st0: dict) -> dict:
    """The chain state of ``st0``'s shape (its configuration and tables) holding ``words``
    (names as :func:`chain_words`; symbols inside a traced step)."""
    return (_ct_from if "svf" in st0 else _dt_from)(words, st0)


def chain_state(words: dict, st0: dict) -> dict:
    """The chain state of ``st0``'s shape holding the kernel's final ``words`` (RLS reset and
    bad-denominator counters as arrays)."""
    st = chain_rebuild(words, st0)
    for r in st["rls"]:
        r.resets, r.bad_denominators = (np.asarray(x) for x in (r.resets, r.bad_denominators))
    return st


def keyphasor_traced(ar, s: dict, x: dict, *, fs: float, half: bool) -> tuple[dict, dict]:
    """keyphasor_step (and with ``half`` dsp.keyphasor.half_angle) on named words: state
    :data:`KEYPHASOR_WORDS` (and ``parity``), inputs ``pulse``, ``delta``; returns (state,
    outputs phi, dphi, ddphi, valid, lost and ``half``)."""
    st, phi, dphi, ddphi, valid, lost = keyphasor_step(
        KeyphasorState(*(s[f] for f in _KP_FIELDS)), x["pulse"], x["delta"], fs=fs, ar=ar)
    state = {f: getattr(st, f) for f in _KP_FIELDS}
    out = {"phi": phi, "dphi": dphi, "ddphi": ddphi, "valid": valid, "lost": lost}
    if half:
        state["parity"], out["half"] = half_angle(s["parity"], s["since"], st.since, phi, ar=ar)
    return state, out


def keyphasor_spec(fmt: str, half: bool) -> dict:
    """The state spec of :func:`keyphasor_traced` from the keyphasor's initial words."""
    st0 = keyphasor_init(ar=make_arith(fmt))
    spec = {f: ("word", getattr(st0, f)) for f in _KP_FIELDS}
    if half:
        spec["parity"] = ("word", st0.since)                 # a zero word
    return spec


@lru_cache(maxsize=32)
def keyphasor_kernel(fs: float, fmt: str, half: bool = False) -> CompiledKernel:
    """keyphasor_step compiled for ``fmt``: inputs pulse (bool), delta (word); outputs phi,
    dphi, ddphi (registers), valid, lost (bool); with ``half`` also the ½X angle ``half``
    (register) of dsp.keyphasor.half_angle, its parity a state word ``parity``."""
    return compile_step(lambda ar, s, x: keyphasor_traced(ar, s, x, fs=fs, half=half), fmt,
                        keyphasor_spec(fmt, half), {"pulse": "bool", "delta": "word"})


# ---- drop-in runners ----------------------------------------------------------------------------
def _account(ar: Arith, res: RunResult) -> None:
    per = [res.counts(b) for b in range(res.leaf_runs.shape[0])]
    ar.counts.update(max(per, key=lambda c: sum(c.values())))
    ar.events.update(res.events)


def _chain_run(rec, cfg, ar, engine, init, kernel, flat, dim, residuals):
    rec = chain._scaled(chain._check_record(rec), cfg.speed_unit)
    batch = rec["y1"].shape[1:]
    ck = kernel(cfg, ar.name)
    res = ck.run({n: ar.encode(rec[n]) for n in _INPUTS}, engine=engine)
    _account(ar, res)
    st0 = init(cfg, ar=ar, batch=batch)
    st = chain_state({n: res.state[n] for n in flat(st0)}, st0)
    theta = np.stack([np.stack([ar.decode(res.outputs[f"theta{i}.{j}"]) for j in range(dim)], 1)
                      for i in range(2)], 1)
    if residuals:
        return st, theta, np.stack([ar.decode(res.outputs[f"eps{i}"]) for i in range(2)], 1)
    return st, theta


def ct_run(rec: dict, cfg: chain.CtConfig, *, ar: Arith, engine: str = "auto",
           residuals: bool = False) -> tuple:
    """As dsp.chain.ct_run, compiled: (state, theta (K, 2, 4, *batch)); engine as
    :meth:`CompiledKernel.run`; ``residuals``: also the a-priori errors (K, 2, *batch)."""
    return _chain_run(rec, cfg, ar, engine, chain.ct_init, ct_kernel, _ct_flat, rm.CT_DIM,
                      residuals)


def dt_run(rec: dict, cfg: chain.DtConfig, *, ar: Arith, engine: str = "auto",
           residuals: bool = False) -> tuple:
    """As dsp.chain.dt_run, compiled: (state, theta (K, 2, d, *batch)) and, with
    ``residuals``, the a-priori errors (K, 2, *batch)."""
    return _chain_run(rec, cfg, ar, engine, chain.dt_init, dt_kernel, _dt_flat,
                      rm.dt_dim(cfg.forcing_lags), residuals)


def keyphasor_run(pulse, delta, *, fs: float, ar: Arith, engine: str = "auto",
                  half: bool = False) -> dict:
    """As dsp.keyphasor.keyphasor_run, compiled: float64 phi, dphi, ddphi; bool valid, lost;
    with ``half`` the ½X angle ``half`` (dsp.keyphasor.half_angle)."""
    pulse, delta = np.asarray(pulse, dtype=bool), np.asarray(delta, dtype=np.float64)
    if pulse.shape != delta.shape:
        raise ValueError(f"pulse and delta shapes differ: {pulse.shape} vs {delta.shape}")
    if not np.all(np.isfinite(delta)) or np.any((delta < 0) | (delta >= 1.0 / fs)):
        raise ValueError("delta must be finite and in [0, 1/fs)")
    res = keyphasor_kernel(float(fs), ar.name, half).run(
        {"pulse": pulse, "delta": ar.encode(delta)}, engine=engine)
    _account(ar, res)
    out = {k: np.asarray(ar.to_float(res.outputs[k]), dtype=np.float64)
           for k in ("phi", "dphi", "ddphi") + (("half",) if half else ())}
    return {**out, "valid": res.outputs["valid"], "lost": res.outputs["lost"]}
