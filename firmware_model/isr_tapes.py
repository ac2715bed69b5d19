"""The sample ISR of :class:`firmware_model.program.Firmware` traced as tapes: the settled and
settling ISR (:func:`isr_tape`) and the window ends (:func:`ends_tape`).

The ISR tape is traced once from the same kernels and program helpers :meth:`Firmware.sample`
calls -- keyphasor (and the ½X angle), the keyphasor's words, the chain (its sin/cos of phi
kept for the orders), the coefficients, the order lanes and their DC references, and every
window lane (Welford for the coefficients and the signal lanes, the mean for the order lanes,
max/min for the residuals); ``ar.section`` marks each kernel's part. The window ends --
window_finish, amplitudes and the SONFIN recall -- are a second tape over a block's window
ends. Both serve every engine: firmware_model.compiled_isr runs them, firmware_model.modelled
schedules their sections.

Window ends inside the ISR tape: each sample outputs the lanes' accumulators, the host reads
them at the samples that end a window; the window's first sample restarts them from the cleared
words (``ar.restart``: charged nothing -- the firmware's clearing is charged at the window end,
as on the counting path).  The samples before the end of the settling time (once per run) run
a second tape of the same step without the window part.
"""

from __future__ import annotations

import numpy as np

from dsp.chain import ct_init, dt_init
from dsp.formats import make_arith
from dsp.sonfin import sonfin_recall
from dsp.trace.compiled_chain import (
    chain_rebuild,
    chain_spec,
    chain_words,
    keyphasor_spec,
    keyphasor_traced,
)
from dsp.trace.interp import CompiledKernel, compile_step
from dsp.trace.tracer import Sym, trace_paths
from dsp.window_stats import (
    WindowState,
    mean_update,
    moment_update,
    range_update,
    welford_update,
    window_finish,
)
from firmware_model.program import Firmware, ct_coefficients

__all__ = ["isr_tape", "ends_tape", "window_ends", "lanes", "band_names", "net_key",
           "ENDS_FORMATS"]

_TAPES: dict = {}           # (tables' settings, format, settled) -> the traced ISR tape
_ENDS: dict = {}            # the tables' key -> the window ends' traced tape (ends_tape)
_KEPT = 16                  # the most recent tables images' window-end tapes
ENDS_FORMATS = ("c3x", "ieee32")
"""Formats whose window ends run as a traced tape (float64's exp, log and asinh are numpy's:
no compiled executor; its window ends stay on the counting path)."""


def net_key(fw: Firmware):
    """The quantized network (a digest) and the selected features, None without tables."""
    return None if fw.net is None else (fw.net_digest, tuple(fw.tables.selection.indices))


def window_ends(fw: Firmware) -> list:
    """The window-end kernels traced as Firmware.finish_windows calls them (window_finish of
    every lane, amplitudes, SONFIN recall), one section each: their root paths (the window-end
    tape's where the format has one)."""
    tape = ends_tape(fw)
    if tape is not None:
        return tape.paths[:1]
    return [trace_paths(_ends_step(fw), make_arith(fw.fmt), {}, _ends_inputs(fw))[0][0]]


def _ends_inputs(fw: Firmware) -> dict:
    """The window-end step's inputs: each lane's accumulator words at the window's end, named
    as the tape's lanes (lanes) without their ``win.`` prefix."""
    return {f"{k}{j}": "word" for k, n in (("m", fw.n_coef), ("s", fw.n_coef), ("p", fw.n_prod),
                                           ("hi", fw.n_range), ("lo", fw.n_range),
                                           ("b", fw.n_moment))
            for j in range(n)}


def _ends_step(fw: Firmware):
    """The window ends as one step: outputs the feature words ``f0..`` and the recall's
    score words ``score0..`` (its class index is host-side: :class:`_HostIndex`)."""
    n_w, c, m = fw.win.n_window, fw.n_coef, fw.n_model

    def step(ar, s, x):
        ar.section("window_finish")
        means, stds = zip(*(window_finish(WindowState(n_w, n_w, x[f"m{j}"], x[f"s{j}"]), ar=ar)
                            for j in range(c)))
        words = [w for pair in zip(means, stds) for w in pair]
        if fw.n_prod:
            ar.section("amplitudes")
            prods = [x[f"p{j}"] for j in range(fw.n_prod)]
            rng = [[x[f"{e}{j}"] for j in range(fw.n_range)] for e in ("hi", "lo")]
            moments = [x[f"b{j}"] for j in range(fw.n_moment)]
            words += fw._amplitudes(prods, means[m:], stds[m:], *rng, moments, ar=ar)
        out = {f"f{i}": w for i, w in enumerate(words)}
        if fw.net is not None:
            ar.section("sonfin")
            res = sonfin_recall(_HostIndex(ar), fw.net,
                                [words[i] for i in fw.tables.selection.indices])
            out.update({f"score{o}": w for o, w in enumerate(res.scores)})
        return {}, out

    return step


def ends_tape(fw: Firmware) -> CompiledKernel | None:
    """The window ends of ``fw``'s tables as one traced tape (:func:`_ends_step`; traced once
    per process for each tables image and format, run by the interpreter: no compile per
    image), or None where a routine of the recall has no compiled executor (float64's exp)."""
    if fw.fmt not in ENDS_FORMATS:
        return None
    key = (fw.fdi, fw.fmt, net_key(fw))
    if key not in _ENDS:
        if len(_ENDS) >= _KEPT:
            _ENDS.pop(next(iter(_ENDS)))
        _ENDS[key] = compile_step(_ends_step(fw), fw.fmt, {}, _ends_inputs(fw))
    return _ENDS[key]


class _Flag(Sym):
    """A traced condition the host also reads as a Python bool (False): the recall's class
    index is host-side bookkeeping beside its CMPF / LDFcond / LDIcond (dsp.sonfin.class_index)."""

    __slots__ = ()

    def __bool__(self):
        return False


class _HostIndex:
    """A tracing arithmetic whose ``gt`` conditions are :class:`_Flag`: traces the recall."""

    def __init__(self, ar) -> None:
        self._ar = ar

    def __getattr__(self, name):
        return getattr(self._ar, name)

    def gt(self, a, b):
        s = self._ar.gt(a, b)
        return _Flag(s.rec, s.kind, s.slot)


def lanes(fw: Firmware) -> dict:
    """The window's lane accumulators by tape name: Welford mean and S (``win.m``, ``win.s``:
    C lanes), the order lanes' means (``win.p``), the orders' DC references (``win.o``), the
    range (``win.hi``, ``win.lo``), the band's moment lanes (``win.b``)."""
    c = fw.n_coef
    return {"win.m": np.broadcast_to(fw.win.mean, (c, fw.batch)),
            "win.s": np.broadcast_to(fw.win.s, (c, fw.batch)),
            "win.p": fw.prod_mean, "win.o": fw.offsets, "win.hi": fw.eps_hi,
            "win.lo": fw.eps_lo,
            "win.b": np.stack(fw.moment_rows()) if fw.n_moment else np.zeros((0, fw.batch))}


def band_names(fw: Firmware) -> list:
    """The band lane's state words by tape name, per probe i (0, 1) ``band{i}.z1``,
    ``band{i}.z2`` (dsp.band.band_step's state), in the order of ``fw.band``'s words."""
    return [f"band{i}.z{j}" for i in range(len(fw.band)) for j in (1, 2)]


def isr_tape(fw: Firmware, settled: bool, *, cleared: bool = False) -> CompiledKernel:
    """The ISR of ``fw``'s tables as one traced tape (traced once per settings and format):
    inputs pulse, delta, y1, y2 and, once ``settled``, the window count's ``inv_n`` and
    ``first``; state the keyphasor's, the chain's and (settled) the window lanes' words;
    outputs valid, lost and (settled) every lane's accumulators after the sample.  With
    ``cleared`` the accumulating lanes (Welford, order and moment means) take their state as
    it is at a window's first sample: whoever runs the tape clears them at each window end
    (the firmware image's background does), instead of the tape's restart select."""
    key = (fw.fdi, fw.fmt, settled, cleared)
    if key not in _TAPES:
        _TAPES[key] = _trace_isr(fw, settled, cleared)
    return _TAPES[key]


def _trace_isr(fw: Firmware, settled: bool, cleared: bool = False) -> CompiledKernel:
    fs, half, ct = float(fw.fdi.fs), bool(fw.fdi.signal), fw.fdi.model == "ct"
    st0 = (ct_init if ct else dt_init)(fw.cfg, ar=make_arith(fw.fmt))
    zero = fw.ar.encode(0.0)
    lanes = {"win.m": fw.n_coef, "win.s": fw.n_coef, "win.p": fw.n_prod,
             "win.o": len(fw.offsets), "win.hi": fw.n_range, "win.lo": fw.n_range,
             "win.b": fw.n_moment} if settled else {}
    band = band_names(fw)

    def step(ar, s, x):
        restart = (lambda first, word, fresh: word) if cleared else ar.restart  # noqa: E731
        ar.section("keyphasor")
        state, kp = keyphasor_traced(ar, s, x, fs=fs, half=half)
        words = fw.keyphasor_words(kp["phi"], kp["dphi"], kp["ddphi"], kp.get("half"), ar=ar)
        words.update(y1=x["y1"], y2=x["y2"])
        ar.section("chain")
        st = fw.chain_step(chain_rebuild(s, st0), words, ar=ar)
        state.update(chain_words(st))
        outs = []
        if band:
            ar.section("band")
            pairs, outs = fw.band_words([[s[band[2 * i]], s[band[2 * i + 1]]]
                                         for i in range(len(band) // 2)], words, ar=ar)
            state.update(zip(band, [w for pair in pairs for w in pair]))
        out = {"valid": kp["valid"], "lost": kp["lost"]}
        if not settled:
            return state, out
        coef = [w for r in st["rls"] for w in r.theta]
        if ct:
            ar.section("coefficients")
            coef = ct_coefficients([r.theta for r in st["rls"]], omega_s=fw.cfg.cutoff, ar=ar)
        if fw.fdi.signal:
            coef = coef + [x["y1"], x["y2"], *st["eps"]]
        first, inv = x["first"], x["inv_n"]
        prods, new = [], {}
        if fw.n_prod:
            ar.section("orders")
            offsets, prods = fw.order_words(words, st["sc"], [s["win.o0"], s["win.o1"]], first,
                                            ar=ar)
            new["win.o0"], new["win.o1"] = offsets
        ar.section("window")
        for j, w in enumerate(coef):
            new[f"win.m{j}"], new[f"win.s{j}"] = welford_update(
                restart(first, s[f"win.m{j}"], zero), restart(first, s[f"win.s{j}"], zero),
                w, inv, ar=ar)
        for j, w in enumerate(prods):
            new[f"win.p{j}"] = mean_update(restart(first, s[f"win.p{j}"], zero), w, inv,
                                           ar=ar)
        for j, w in enumerate(st["eps"][:fw.n_range]):
            new[f"win.hi{j}"], new[f"win.lo{j}"] = range_update(s[f"win.hi{j}"], s[f"win.lo{j}"],
                                                                w, first, ar=ar)
        for i, b in enumerate(outs):
            names = [f"win.b{4 * i + j}" for j in range(4)]
            new.update(zip(names, moment_update([restart(first, s[n], zero) for n in names],
                                                b, inv, ar=ar)))
        state.update(new)
        return state, {**out, **new}

    spec = {**keyphasor_spec(fw.fmt, half), **chain_spec(st0)}
    spec.update({name: ("word", zero) for name in band})
    spec.update({f"{name}{j}": ("word", zero) for name, n in lanes.items() for j in range(n)})
    inputs = {"pulse": "bool", "delta": "word", "y1": "word", "y2": "word"}
    if settled:
        inputs.update(inv_n="reg", first="bool")
    return compile_step(step, fw.fmt, spec, inputs)
