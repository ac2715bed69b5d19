"""The firmware's variables by name, and the per-variable fixed-point firmware built on them.

A fixed-point design names every word the firmware stores (docs/arithmetic-fixed.md §9-§10):
the host's range analysis records each one's values in float64, and the fixed firmware
requantizes each one into its own Q format where its kernel hands it back.  Both run the
firmware with :class:`WordProbe` as its probe (Firmware.probe: called after each kernel, before
the kernel's counts are charged, so the requantizing shifts are charged to the kernel).

How the words are named, without touching the kernels: the format is a :class:`LoggingArith`,
whose ``store`` and ``recip`` also log what they produce.  A logged store is named by identity
when the word is one the firmware keeps under a name -- the compiled path's state names
(dsp.trace.compiled_chain.chain_words: ``svf.y1.2``, ``rls0.theta1``, ``rls0.p4``;
dsp.keyphasor state fields) or a kernel's output -- and otherwise by the kernel's documented
schedule of scratch spills (:func:`_scratch`: the RLS's h, or f and k for the UD form; SONFIN's
layer words x_s, u, q, s), checked by count.  Reciprocals are registers, named by the same
schedules (:func:`_recips`): the RLS's denominator and its reciprocal (for the UD form each
alpha_j and 1/alpha_j, alpha_d being the denominator), 1/n of the window, the keyphasor's
1/period, SONFIN's 1/sum.

Names are ``array.word``: the firmware array (firmware_model.program.HOMES) and the word.
The regressors are words named elsewhere: CT psi_i = (chain.svf.y{i}.2, chain.svf.y{i}.1,
chain.svf.uc.0, chain.svf.us.0), DT psi_i = (chain.lag.y{i}_1, chain.lag.y{i}_2, chain.f1,
chain.f2).  Window-end features are window.mean.*, window.std.* and the orders' amplitude and
signal words.  SONFIN layers are one variable each (all rules / memberships alike).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from dsp.formats.fixed import QFormat
from dsp.formats.fixed_arith import FixedArith

__all__ = ["LoggingArith", "LoggedFixed", "WordProbe", "per_variable"]


def per_variable(fw, working: QFormat, formats: dict) -> None:
    """Make ``fw`` (a Firmware whose state was encoded in ``working``) the per-variable
    fixed-point firmware: registers in ``working``, every named word through its format."""
    fw.ar = LoggedFixed(working, formats=formats)
    fw.probe = WordProbe(fw, keep=False)


class LoggingArith:
    """A format that also logs each store (a fresh array, so identity names it) and each
    reciprocal (its argument and result) until :meth:`take`."""

    def __init__(self, *args, **kw) -> None:
        super().__init__(*args, **kw)
        self.stores: list = []
        self.recips: list = []

    def store(self, v):
        w = np.array(super().store(v))
        self.stores.append(w)
        return w

    def recip(self, a):
        r = super().recip(a)
        self.recips.append((a, r))
        return r

    def take(self) -> tuple[list, list]:
        """The stores and reciprocals logged since the last call."""
        out = self.stores, self.recips
        self.stores, self.recips = [], []
        return out


class LoggedFixed(LoggingArith, FixedArith):
    """Fixed point with per-variable formats, logged: :class:`WordProbe` requantizes each
    named word through its variable's format (FixedArith.requantize) where the kernel hands
    it back."""


class WordProbe:
    """The firmware's probe (Firmware.probe, called after each kernel): names the kernel's
    words; on a :class:`LoggedFixed` requantizes each through its variable's format (the
    shifts charged to the kernel); with ``keep`` keeps their values, decoded to float64."""

    def __init__(self, fw, *, keep: bool = True) -> None:
        from dsp.band import MOMENT_NAMES
        from dsp.orders import amplitude_names, lane_names
        from dsp.signal_stats import SIGNAL_NAMES
        from firmware_model.tables import SIGNAL_LANES, coefficient_names
        self.fw = fw
        self.moments = MOMENT_NAMES
        coef = coefficient_names(fw.fdi.model, fw.fdi.forcing_lags) if fw.fdi.model == "ct" \
            else ()
        self.coef = coef
        self.lanes = (coefficient_names(fw.fdi.model, fw.fdi.forcing_lags)
                      + (SIGNAL_LANES if fw.fdi.signal else ()))
        self.products = lane_names(fw.orders, residual=fw.fdi.signal) if fw.n_prod else ()
        self.ends = ((amplitude_names(fw.orders) if fw.n_prod else ())
                     + (SIGNAL_NAMES if fw.fdi.signal else ()))
        self.keep = keep
        self.values: dict[str, list] = defaultdict(list)
        self.unnamed = 0          # kernel calls whose scratch did not follow the schedule

    def __call__(self, kernel: str, result) -> None:
        stores, recips = self.fw.ar.take()
        named = self._named(kernel, result)
        known = {id(w) for _, w in named} | {id(w.base) for _, w in named
                                              if isinstance(w, np.ndarray) and w.base is not None}
        anon = [w for w in stores if id(w) not in known]
        names = _scratch(kernel, self.fw)
        if len(anon) == len(names):
            named += [(n, w) for n, w in zip(names, anon) if n is not None]
        else:                     # a rare path (an RLS reset re-stores P): counted, not named
            self.unnamed += 1
        if isinstance(self.fw.ar, FixedArith):       # the words, not the registers below
            for name, w in named:
                w[...] = self.fw.ar.requantize(w, name)
        if not self.keep:
            return
        rnames = _recips(kernel, self.fw)
        if len(recips) != len(rnames):
            raise RuntimeError(f"{kernel}: {len(recips)} reciprocals, the schedule names "
                               f"{len(rnames)}: firmware_model/per_variable.py must follow the "
                               f"kernel")
        for (arg, res), (an, rn) in zip(recips, rnames):
            named += ([(an, arg)] if an else []) + [(rn, res)]
        ar = self.fw.ar
        for name, w in named:
            self.values[name].append(np.asarray(ar.decode(w), dtype=np.float64).ravel())

    def _named(self, kernel: str, result) -> list:
        """(name, word) of the words the firmware keeps under a name after ``kernel``."""
        fw = self.fw
        if kernel in ("acquire", "keyphasor"):
            out = [(f"{'io' if kernel == 'acquire' else 'keyphasor'}.{k}", w)
                   for k, w in result.items()]
            if kernel == "keyphasor":
                from dsp.trace.compiled_chain import KEYPHASOR_WORDS
                out += [(f"keyphasor.{f}", getattr(fw.kp, f)) for f in KEYPHASOR_WORDS]
                if fw.fdi.signal:
                    out.append(("keyphasor.parity", fw.kp_parity))
            return out
        if kernel == "chain":
            from dsp.trace.compiled_chain import chain_words
            out = [(f"chain.{k}", w) for k, w in chain_words(fw.chain).items()
                   if not k.endswith((".resets", ".bad"))]
            return out + [(f"chain.eps{i}", w) for i, w in enumerate(fw.chain["eps"])]
        if kernel == "band":
            states, outs = result
            return [(f"band.y{i}.z{j}", w) for i, st in enumerate(states, start=1)
                    for j, w in enumerate(st, start=1)] + \
                [(f"band.b{i}", w) for i, w in enumerate(outs, start=1)]
        if kernel == "coefficients":
            return [(f"coefficients.{n}", w) for n, w in zip(self.coef, result)]
        if kernel == "orders":
            offsets, words = result
            return [(f"orders.offset{i}", w) for i, w in enumerate(offsets, start=1)] + \
                [(f"orders.{n}", w) for n, w in zip(self.products, words)]
        if kernel == "window":
            out = _lanes("window.mean", self.lanes, fw.win.mean) + \
                _lanes("window.s", self.lanes, fw.win.s)
            if fw.n_prod:
                out += _lanes("orders.mean", self.products, fw.prod_mean)
            if fw.n_range:
                out += _lanes("orders.hi", ("eps1", "eps2"), fw.eps_hi) + \
                    _lanes("orders.lo", ("eps1", "eps2"), fw.eps_lo)
            if fw.n_moment:       # each power's word holds both probes: name its rows
                out += [(f"band.mean.{self.moments[4 * i + j]}", m[i])
                        for j, m in enumerate(fw.moment_mean) for i in range(len(m))]
            return out
        if kernel == "window_finish":
            return _lanes("window.std", self.lanes, result[1])
        if kernel == "amplitudes":
            return [(f"orders.{n}", w) for n, w in zip(self.ends, result)]
        if kernel == "sonfin":
            return [("sonfin.y", w) for w in result.scores] + \
                [("sonfin.F", w) for w in result.firing]
        return []


def _lanes(prefix: str, names, word) -> list:
    """(prefix.lane, row) of a lane-stacked word (L, B); each row's base is the stored word."""
    return [(f"{prefix}.{n}", word[i]) for i, n in enumerate(names)]


def _rls_scratch(i: int, r) -> tuple:
    """The RLS's scratch spills in store order (dsp.rls schedule): h_j, or for the UD form
    f_1..f_d-1 then k_i as each column j updates k_0..k_j-1 and stores k_j."""
    d = r.dim
    if r.form == "conventional":
        return tuple(f"chain.rls{i}.h{j}" for j in range(d))
    f = tuple(f"chain.rls{i}.f{j}" for j in range(1, d))
    return f + tuple(f"chain.rls{i}.k{m}" for j in range(d) for m in range(j + 1))


def _fit_scratch(fw) -> tuple:
    """The order fit's stores before its amplitudes, in store order (dsp.orders.order_fit,
    dsp.cholesky): per column j of the factor 1 / L_jj then L's entries below it, then per
    probe i z, the residual power (with ``signal``) and x."""
    d = 2 * len(fw.orders)
    out = sum((("orders.fit.rdiag",) + ("orders.fit.L",) * (d - 1 - j) for j in range(d)), ())
    for i in (1, 2):
        out += (f"orders.fit.z{i}",) * d + ((f"orders.power{i}",) if fw.fdi.signal else ())
        out += (f"orders.fit.x{i}",) * d
    return out


def _scratch(kernel: str, fw) -> tuple:
    """Names of ``kernel``'s stores not kept under a name, in store order (None: a cleared
    word, 0)."""
    if kernel == "chain":
        lead = ("chain.f1", "chain.f2") if fw.fdi.model == "dt" and not fw.fdi.forcing_lags \
            else ()
        return lead + sum((_rls_scratch(i, r) for i, r in enumerate(fw.chain["rls"])), ())
    if kernel == "coefficients":
        return ("coefficients.e_1", "coefficients.e_2")   # each probe's e before the mean
    if kernel == "window_finish":
        return (None,)
    if kernel == "amplitudes":
        return _fit_scratch(fw) + (None,) * (fw.n_prod + fw.n_moment)
    if kernel == "sonfin":
        net = fw.net
        n = net.n_inputs
        return (("sonfin.x_s",) * (n if net.offset is not None else 0)
                + ("sonfin.u",) * (n if net.lt is not None else 0)
                + ("sonfin.q",) * len(net.centre) + ("sonfin.s",) * len(net.rule_mf))
    return ()


def _recips(kernel: str, fw) -> tuple:
    """(argument name or None, result name) of ``kernel``'s reciprocals, in call order."""
    if kernel == "keyphasor":
        return ((None, "keyphasor.recip_period"), (None, "keyphasor.recip_span"))
    if kernel == "chain":
        out = ()
        for i, r in enumerate(fw.chain["rls"]):
            if r.form == "conventional":
                out += ((f"chain.rls{i}.den", f"chain.rls{i}.recip_den"),)
            else:
                out += tuple((f"chain.rls{i}.alpha{j}", f"chain.rls{i}.recip_alpha{j}")
                             for j in range(1, r.dim + 1))
        return out
    if kernel == "window":
        return ((None, "window.inv_n"),)
    if kernel == "amplitudes" and fw.fdi.signal:
        return ((None, "orders.recip_std(eps1)"), (None, "orders.recip_std(eps2)"),
                ("orders.var(y1)", "orders.recip_var(y1)"),
                ("orders.var(y2)", "orders.recip_var(y2)"))
    if kernel == "sonfin":
        return ((None, "sonfin.recip_sum"),)
    return ()
