"""The per-sample feature chain: acquire -> SVF -> regressors -> RLS x 2 (paper Fig. 1, section I).

Case 1 (CT, eqs. 24-38): per sample the inputs y1, y2, phi, phi', phi'' (words, as the
acquisition ISR leaves them in memory; phi reduced modulo 2 pi as the keyphasor gives it) go
through four SVFs (y1, y2 and the two forcing regressors u_c, u_s of dsp.rotor_models -- the
same filter on both sides of the model equation), then one RLS per probe (d = 4).

Case 2 (DT, eqs. 45-47): no SVF; f1(k), f2(k) are computed and stored, the lagged words
y_i(k-1), y_i(k-2) (and f(k-1) with ``forcing_lags``, eq. 45 as printed) are a shift register in
memory, one RLS per probe (d = 4, or 6 with the lags: dsp.rotor_models).

Each step leaves both RLS's a-priori errors eps_i(k) (dsp.rls.rls_step: the word the RLS
stored for its update) in ``st["eps"]``: the model residual of dsp.signal_stats; and the
registers (sin phi, cos phi) of the forcing in ``st["sc"]``, which the order products reuse
(dsp.orders.order_lanes ``sc``: one sin/cos per sample period).

Schedule: each stage is a kernel with its own documented schedule (dsp.svf, dsp.rls,
dsp.rotor_models); between stages values pass as words in memory (the SVF outputs ARE the SVF
state words, so they cost no copy).  Everything here is in ``ar``; :func:`ct_reference` and
:func:`dt_reference` are the plain float64 (scipy/numpy) oracles of the same chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp import rotor_models as rm
from dsp.rls import rls_init, rls_reference, rls_step
from dsp.svf import (
    DEFAULT_CUTOFF,
    check_words,
    svf_coeffs,
    svf_design,
    svf_init,
    svf_reference,
    svf_step,
)

__all__ = ["CtConfig", "DtConfig", "ct_init", "ct_step", "ct_run", "ct_reference",
           "dt_init", "dt_step", "dt_run", "dt_reference"]

_INPUTS = ("y1", "y2", "phi", "dphi", "ddphi")


@dataclass(frozen=True)
class CtConfig:
    """Case-1 chain settings: SVF (order, cutoff rad/s, method), sample rate, RLS (lam, p0,
    ``rls_form`` one of dsp.rls.FORMS).

    ``speed_unit``: rad/s per unit of the dphi input word (ddphi in units of speed_unit**2);
    the record given to :func:`ct_run` is in rad/s and is divided by it before encoding.
    """

    fs: float = 200.0
    cutoff: float = DEFAULT_CUTOFF
    order: int = 4
    method: str = "zoh"
    lam: float = 1.0
    p0: float = 1e6
    trace_max: float | None = None
    speed_unit: float = 1.0
    rls_form: str = "conventional"


@dataclass(frozen=True)
class DtConfig:
    """Case-2 chain settings: forcing form (eq. 45 'literal' or 'unbalance'), ``forcing_lags``
    (eq. 45's f(k-1) regressors: d = 6; without them d = 4), w_ref, RLS; ``speed_unit`` as in
    :class:`CtConfig`."""

    fs: float = 200.0
    forcing: str = "unbalance"
    omega_ref: float = 2.0 * np.pi * 50.0
    forcing_lags: bool = False
    lam: float = 1.0
    p0: float = 1e6
    trace_max: float | None = None
    speed_unit: float = 1.0
    rls_form: str = "conventional"


def ct_init(cfg: CtConfig, *, ar, batch: tuple = ()) -> dict:
    """Coefficient tables and zero state of the CT chain ``cfg`` in ``ar``, streams ``batch``."""
    if cfg.order < 3:
        raise ValueError(f"order must be >= 3 for the CT model (needs y''), got {cfg.order}")
    co = svf_coeffs(svf_design(order=cfg.order, cutoff=cfg.cutoff, fs=cfg.fs,
                               method=cfg.method), ar=ar)
    svf = {k: svf_init(co, ar=ar, batch=batch) for k in ("y1", "y2", "uc", "us")}
    rls = [rls_init(rm.CT_DIM, p0=cfg.p0, ar=ar, batch=batch, form=cfg.rls_form)
           for _ in range(2)]
    zero = ar.encode(np.zeros(batch)) if batch else ar.encode(0.0)
    return {"cfg": cfg, "coeffs": co, "svf": svf, "rls": rls, "eps": [zero, zero]}


def ct_step(st: dict, x: dict, *, ar) -> dict:
    """One sample of the CT chain state ``st`` in ``ar``; ``x`` maps 'y1', 'y2', 'phi', 'dphi',
    'ddphi' to words."""
    _check_inputs(x)
    cfg, co, svf = st["cfg"], st["coeffs"], st["svf"]
    phi = ar.load(x["phi"])
    st["sc"] = (ar.sin(phi), ar.cos(phi))
    u_c, u_s = rm.ct_forcing(phi, ar.load(x["dphi"]), ar.load(x["ddphi"]), omega_s=cfg.cutoff,
                             ar=ar, speed_unit=cfg.speed_unit, sc=st["sc"])
    out = {}
    for key, u in (("uc", u_c), ("us", u_s), ("y1", ar.load(x["y1"])), ("y2", ar.load(x["y2"]))):
        svf[key], out[key] = svf_step(svf[key], u, co, ar=ar)
    eps = []
    for i, key in enumerate(("y1", "y2")):
        psi = [out[key][2], out[key][1], out["uc"][0], out["us"][0]]
        st["rls"][i], e = rls_step(st["rls"][i], psi, out[key][0], lam=cfg.lam, ar=ar,
                                   trace_max=cfg.trace_max)
        eps.append(e)
    st["eps"] = eps
    return st


def ct_run(rec: dict, cfg: CtConfig, *, ar) -> tuple[dict, np.ndarray]:
    """Run the CT chain ``cfg`` over a record (arrays (K, *batch)) in ``ar``.

    Returns (state, theta history (K, 2, 4, *batch) as float64 decodes).
    """
    return _run(rec, cfg, ct_init, ct_step, rm.CT_DIM, ar)


def dt_init(cfg: DtConfig, *, ar, batch: tuple = ()) -> dict:
    """Zero state of the DT chain ``cfg`` in ``ar`` (lag words, two RLS of dimension 4 or 6),
    streams ``batch``."""
    if cfg.forcing not in rm.DT_FORCING:
        raise ValueError(f"forcing must be one of {rm.DT_FORCING}, got {cfg.forcing!r}")
    zero = ar.encode(np.zeros(batch)) if batch else ar.encode(0.0)
    names = ("y1_1", "y1_2", "y2_1", "y2_2") + (("f1_1", "f2_1") if cfg.forcing_lags else ())
    lags = {k: zero for k in names}
    rls = [rls_init(rm.dt_dim(cfg.forcing_lags), p0=cfg.p0, ar=ar, batch=batch,
                    form=cfg.rls_form)
           for _ in range(2)]
    return {"cfg": cfg, "lags": lags, "rls": rls, "eps": [zero, zero]}


def dt_step(st: dict, x: dict, *, ar) -> dict:
    """One DT chain sample (eqs. 45-47) in ``ar``; ``st`` and ``x`` as for :func:`ct_step`."""
    _check_inputs(x)
    cfg, lg, eps = st["cfg"], st["lags"], []
    phi = ar.load(x["phi"])
    st["sc"] = (ar.sin(phi), ar.cos(phi))
    f1, f2 = rm.dt_forcing(phi, ar.load(x["dphi"]), ar.load(x["ddphi"]), forcing=cfg.forcing,
                           omega_ref=cfg.omega_ref, ar=ar, speed_unit=cfg.speed_unit,
                           sc=st["sc"])
    f1, f2 = ar.store(f1), ar.store(f2)
    for i, key in enumerate(("y1", "y2")):
        psi = [lg[key + "_1"], lg[key + "_2"], f1, lg["f1_1"], f2, lg["f2_1"]] \
            if cfg.forcing_lags else [lg[key + "_1"], lg[key + "_2"], f1, f2]
        st["rls"][i], e = rls_step(st["rls"][i], psi, x[key], lam=cfg.lam, ar=ar,
                                   trace_max=cfg.trace_max)
        eps.append(e)
        lg[key + "_2"], lg[key + "_1"] = lg[key + "_1"], x[key]
    st["eps"] = eps
    if cfg.forcing_lags:
        lg["f1_1"], lg["f2_1"] = f1, f2
    return st


def dt_run(rec: dict, cfg: DtConfig, *, ar) -> tuple[dict, np.ndarray]:
    """Run the DT chain ``cfg`` over a record in ``ar``; returns (state, theta (K, 2, d, ...)),
    d = rotor_models.dt_dim(cfg.forcing_lags)."""
    return _run(rec, cfg, dt_init, dt_step, rm.dt_dim(cfg.forcing_lags), ar)


def _run(rec: dict, cfg, init, step, dim: int, ar) -> tuple[dict, np.ndarray]:
    """The sample loop of both chains: encode the inputs, step, decode theta."""
    rec = _scaled(_check_record(rec), cfg.speed_unit)
    k_len, batch = rec["y1"].shape[0], rec["y1"].shape[1:]
    st = init(cfg, ar=ar, batch=batch)
    hist = np.empty((k_len, 2, dim) + batch)
    for k in range(k_len):
        step(st, {n: ar.encode(rec[n][k]) for n in _INPUTS}, ar=ar)
        hist[k] = [[ar.decode(w) for w in r.theta] for r in st["rls"]]
    return st, hist


def _check_inputs(x: dict) -> None:
    missing = [n for n in _INPUTS if n not in x]
    if missing:
        raise ValueError(f"missing inputs {missing}")
    for n in _INPUTS:
        check_words(n, x[n])


def _check_record(rec: dict) -> dict:
    missing = [n for n in _INPUTS if n not in rec]
    if missing:
        raise ValueError(f"record is missing {missing}")
    out = {n: np.asarray(rec[n], dtype=np.float64) for n in _INPUTS}
    shape = out["y1"].shape
    for n, v in out.items():
        if v.shape != shape or v.ndim < 1:
            raise ValueError(f"{n}: shape {v.shape}, expected {shape} with a time axis")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{n}: non-finite sample")
    return out


def _scaled(rec: dict, speed_unit: float) -> dict:
    """The record as the input words hold it: speed in speed_unit, acceleration in its square."""
    return dict(rec, dphi=rec["dphi"] / speed_unit, ddphi=rec["ddphi"] / speed_unit ** 2)


def ct_reference(rec: dict, cfg: CtConfig) -> np.ndarray:
    """Plain float64 CT chain ``cfg`` over record ``rec`` (scipy SVF, numpy, textbook RLS).

    Returns theta (K, 2, 4).
    """
    rec = _check_record(rec)
    design = svf_design(order=cfg.order, cutoff=cfg.cutoff, fs=cfg.fs, method=cfg.method)
    w, a = rec["dphi"] / cfg.cutoff, rec["ddphi"] / cfg.cutoff ** 2
    s, c = np.sin(rec["phi"]), np.cos(rec["phi"])
    uc = svf_reference(a * s + w * w * c, design)[:, 0]
    us = svf_reference(a * c - w * w * s, design)[:, 0]
    out = []
    for key in ("y1", "y2"):
        fy = svf_reference(rec[key], design)
        psi = np.stack([fy[:, 2], fy[:, 1], uc, us], axis=1)
        out.append(rls_reference(psi, fy[:, 0], lam=cfg.lam, p0=cfg.p0))
    return np.stack(out, axis=1)


def dt_reference(rec: dict, cfg: DtConfig) -> np.ndarray:
    """Plain float64 DT chain ``cfg`` over record ``rec`` (numpy, textbook RLS): theta (K, 2, d)."""
    rec = _check_record(rec)
    if cfg.forcing == "literal":
        amp = rec["ddphi"] / cfg.omega_ref ** 2
    else:
        amp = (rec["dphi"] / cfg.omega_ref) ** 2
    f1, f2 = amp * np.cos(rec["phi"]), amp * np.sin(rec["phi"])
    out = []
    for key in ("y1", "y2"):
        y = rec[key]
        cols = [f1, _lag(f1, 1), f2, _lag(f2, 1)] if cfg.forcing_lags else [f1, f2]
        psi = np.stack([_lag(y, 1), _lag(y, 2)] + cols, axis=1)
        out.append(rls_reference(psi, y, lam=cfg.lam, p0=cfg.p0))
    return np.stack(out, axis=1)


def _lag(v: np.ndarray, n: int) -> np.ndarray:
    return np.concatenate([np.zeros(n), v[:-n]])
