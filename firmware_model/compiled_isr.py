"""The sample ISR of :class:`firmware_model.program.Firmware` on compiled tapes, a block at a time.

The same kernels as :meth:`Firmware.sample`, the same words, the same charges -- reordered by
kernel instead of by sample, which the data flow allows (each kernel only reads what the ones
before it wrote):

    acquire, window_finish,             elementwise in time: one vectorized pass of the
    amplitudes, sonfin                  counting arithmetic over the block
    rails, decision                     a fixed mix per sample / per window end (the window
                                        marks -- no valid angle, rail hits -- summed per window)
    coefficients, orders                elementwise, per sample: stateless tapes
    keyphasor, chain, window            recursive in time: the kernels' own steps traced once
                                        and run compiled (dsp.chain_fast, dsp.trace_exec)

The window runs three lane kernels -- Welford for the coefficients (and the signal lanes), the
mean for the order products, max/min for the residuals' range lanes -- with 1/n (and the
first-sample flag) computed once per sample; each window of the block is its own lane from
the cleared accumulators (windows are tumbling, so they are independent), the one left open at
the block's end carries over.  Cycles: every compiled step reports the path it took (an RLS reset is a
path of its own), each path's mix is priced once by the Ledger, and a sample period costs the
sum over its kernels -- per stream; over a batch, the stream that spent the most.  For one
stream the result equals the counting path's record for record and cycle for cycle
(tests/test_compiled_isr.py); formats c3x, float64 and ieee32 (the fixed-point formats have
no compiled executor and step the counting path).
"""

from __future__ import annotations

from collections import Counter
from functools import lru_cache

import numpy as np

from dsp import rotor_models as rm
from dsp.chain_fast import (KEYPHASOR_WORDS, chain_kernel, chain_state, chain_words,
                            keyphasor_kernel, mean_kernel, range_kernel, window_kernel)
from dsp.orders import order_products
from dsp.keyphasor import KeyphasorState
from dsp.trace_exec import AUTO_CODEGEN_SAMPLES, FORMATS, CompiledKernel, compile_step
from dsp.window_stats import WindowState, window_first, window_inverse
from firmware_model.accounting import KernelStats
from firmware_model.program import ISR_CONTEXT, Firmware, WindowOut, ct_coefficients, lanes
from firmware_model.undecided import RAILS_MIX

__all__ = ["CompiledIsr", "compiled_formats"]


def compiled_formats() -> tuple[str, ...]:
    """Number formats the compiled ISR runs (the others step the counting path)."""
    return tuple(FORMATS)


class CompiledIsr:
    """Runs blocks of samples through a :class:`Firmware` (its state, ledger and events).

    Parameters
    ----------
    fw : Firmware
        Attached to its ledger; its format must be one of :func:`compiled_formats`.
    engine : str
        How the tapes run (dsp.trace_exec): 'codegen', 'interp', or 'auto': machine code when
        cached or once ``expected`` plus the samples x streams run so far reach
        AUTO_CODEGEN_SAMPLES.
    expected : int
        Samples x streams the caller expects to run (a hint for 'auto').
    """

    def __init__(self, fw: Firmware, *, engine: str = "auto", expected: int = 0) -> None:
        if fw.fmt not in FORMATS:
            raise ValueError(f"no compiled ISR for format {fw.fmt!r} (compiled: {FORMATS})")
        if engine not in ("auto", "codegen", "interp"):
            raise ValueError(f"engine {engine!r}; expected 'auto', 'codegen' or 'interp'")
        self.fw, self.streamed, self.choice = fw, expected, engine
        self.kp = keyphasor_kernel(float(fw.fdi.fs), fw.fmt, bool(fw.fdi.signal))
        self.chain = chain_kernel(fw.cfg, fw.fmt)
        self.window = window_kernel(fw.fmt)
        self.mean = mean_kernel(fw.fmt)
        self.coefficients = _coefficients_kernel(float(fw.cfg.cutoff), fw.fmt) \
            if fw.fdi.model == "ct" else None
        self.orders = _orders_kernel(fw.fmt, fw.orders) if fw.n_prod else None
        self.range = range_kernel(fw.fmt) if fw.n_range else None
        fw.ar.reset_counts()
        window_inverse(1, ar=fw.ar)
        if fw.n_range:
            window_first(1, ar=fw.ar)
        self.once = Counter(fw.ar.counts)   # the window's count, 1/n (first flag), per sample

    def block(self, y1, y2, pulse, timing) -> tuple[np.ndarray, list[tuple[int, WindowOut]]]:
        """Samples (K, B) through the ISR; returns each period's sample-ISR cycles (K,) and the
        window outputs, each with the block index of the sample that ended it."""
        fw, n = self.fw, len(y1)
        self.engine = self.choice if self.choice != "auto" else \
            "codegen" if self.streamed >= AUTO_CODEGEN_SAMPLES else "auto"
        self.streamed += n * fw.batch
        cycles = np.zeros(n, np.int64)
        self._vector(cycles, "isr", None, ISR_CONTEXT)
        if fw.adc is not None:
            self._vector(cycles, "adc", None, {"LDI": 2})
        x = self._vector(cycles, "acquire", fw._acquire_words, y1, y2, timing, inline=True)
        words, no_angle = self._keyphasor(pulse, x.pop("delta"), cycles)
        x.update(words)
        theta, eps = self._chain(x, cycles)
        start = min(max(fw.settle - fw.k, 0), n)
        outs = []
        if start < n:
            thetas = [[w[start:] for w in t] for t in theta]
            if fw.fdi.model == "dt":
                coef = [w for t in thetas for w in t]
            else:
                coef = self._stateless(cycles[start:], "coefficients", self.coefficients,
                                       {f"t{i}.{j}": w for i, t in enumerate(thetas)
                                        for j, w in enumerate(t)})
            eps = [e[start:] for e in eps]
            if fw.fdi.signal:
                coef = list(coef) + [x["y1"][start:], x["y2"][start:], *eps]
            prods = self._stateless(cycles[start:], "orders", self.orders,
                                    {k: x[k][start:] for k in ("y1", "y2", "phi", "half")
                                     if k in x}) if fw.n_prod else []
            marks = fw.window_marks(no_angle[start:], y1[start:], y2[start:])
            if fw.adc is not None:              # the rail counts, every sample in a window
                price = fw.ledger.price("rails", RAILS_MIX, inline=True)
                fw.ledger.kernels.setdefault("rails", KernelStats()).add(price, n - start)
                cycles[start:] += price
            outs = self._windows(np.stack(coef, 1), np.stack(prods, 1) if fw.n_prod else None,
                                 np.stack(eps, 1) if fw.n_range else None, marks, start,
                                 cycles)
        fw.k += n
        return cycles, outs

    # ---- recursive kernels ----------------------------------------------------------------
    def _keyphasor(self, pulse, delta, cycles) -> dict:
        fw, ar = self.fw, self.fw.ar
        state = {f: getattr(fw.kp, f) for f in KEYPHASOR_WORDS}
        if fw.fdi.signal:
            state["parity"] = fw.kp_parity
        res = self.kp.run({"pulse": pulse, "delta": delta}, state, engine=self.engine)
        fw.kp = KeyphasorState(*(res.state[f] for f in KEYPHASOR_WORDS))
        if fw.fdi.signal:
            fw.kp_parity = res.state["parity"]
        flags = [np.asarray(res.outputs[f], dtype=bool).reshape(len(pulse), fw.batch)
                 for f in ("lost", "valid")]
        no_angle = fw.note_lost(*flags)
        ar.reset_counts()
        words = fw.keyphasor_words(res.outputs["phi"], res.outputs["dphi"], res.outputs["ddphi"],
                                   res.outputs.get("half"))
        self._paths(cycles, "keyphasor", self.kp, res, ar.counts)
        return words, no_angle

    def _chain(self, x, cycles) -> list:
        fw = self.fw
        res = self.chain.run({k: x[k] for k in ("y1", "y2", "phi", "dphi", "ddphi")},
                             chain_words(fw.chain), engine=self.engine)
        fw.chain = chain_state(res.state, fw.chain)
        self._paths(cycles, "chain", self.chain, res, Counter())
        return ([[res.outputs[f"theta{i}.{j}"] for j in range(len(r.theta))]
                 for i, r in enumerate(fw.chain["rls"])],
                [res.outputs[f"eps{i}"] for i in range(len(fw.chain["rls"]))])

    def _windows(self, coef, prods, eps, marks, start, cycles) -> list[tuple[int, WindowOut]]:
        """Coefficient words (K', C, B), order-product words (K', P, B), residual words for
        the range lanes (K', 2, B) and the window marks (K', M, B: no valid angle, rail hits;
        Firmware.window_marks) from block index ``start`` on into the windows."""
        fw, win = self.fw, self.fw.win
        n_w, total = win.n_window, coef.shape[0]
        head = min(n_w - win.n, total)                  # the rest of the open window
        full = (total - head) // n_w
        tail = total - head - full * n_w
        groups = [(self.window, coef, {"mean": win.mean, "s": win.s})]
        if fw.n_prod:
            groups.append((self.mean, prods, {"mean": fw.prod_mean}))
        if fw.n_range:
            groups.append((self.range, eps, {"hi": fw.eps_hi, "lo": fw.eps_lo}))
        done, ends, flags = [], [], []                  # per window: a state per group
        heads = [self._lanes(k, x[:head], win.n, st) for k, x, st in groups]
        was = fw.win_marks + marks[:head].sum(0)
        if win.n + head == n_w:
            done.append(heads)
            ends.append(head - 1)
            flags.append(was)
            opened = (0, None, np.zeros_like(fw.win_marks))
        else:
            opened = (win.n + head, heads, was)
        if full:                                        # every full window a lane of one run
            runs = [self._lanes(k, np.moveaxis(x[head:head + full * n_w].reshape(
                (full, n_w) + x.shape[1:]), 1, 0), 0, None) for k, x, _ in groups]
            done += [[{f: v[w] for f, v in r.items()} for r in runs] for w in range(full)]
            ends += [head + (w + 1) * n_w - 1 for w in range(full)]
            flags += list(marks[head:head + full * n_w].reshape(
                (full, n_w) + marks.shape[1:]).sum(1))
        if tail:                                        # left open for the next block
            opened = (tail, [self._lanes(k, x[total - tail:], 0, None) for k, x, _ in groups],
                      marks[total - tail:].sum(0))
        self._reopen(*opened)
        price = fw.ledger.price("window", self.once
                                + lanes(self.window.path_counts[0], fw.n_coef)
                                + lanes(self.mean.path_counts[0], fw.n_prod)
                                + (lanes(self.range.path_counts[0], fw.n_range)
                                   if fw.n_range else Counter()))
        fw.ledger.kernels.setdefault("window", KernelStats()).add(price, total)
        cycles[start:] += price
        if not done:
            return []
        stack = lambda g, f: np.stack([d[g][f] for d in done], 1)      # noqa: E731  (L, W, B)
        fw._cycles = 0
        r = 1 + bool(fw.n_prod)                                         # the range group
        feats, scores, decision = fw.finish_windows(
            WindowState(n_w, n_w, stack(0, "mean"), stack(0, "s")),
            stack(1, "mean") if fw.n_prod else fw.prod_mean,
            stack(r, "hi") if fw.n_range else None, stack(r, "lo") if fw.n_range else None,
            calls=len(done))
        end = fw._cycles
        outs = []
        for w, k in enumerate(ends):
            fw._cycles = 0
            out = fw.window_out(feats[w], None if scores is None else scores[w],
                                None if decision is None else decision[w], marks=flags[w])
            cycles[start + k] += end + fw._cycles
            outs.append((start + k, out))
        return outs

    def _reopen(self, n: int, states, marks) -> None:
        """The window left open after the block: its count, accumulators (None: cleared) and
        marks (no-angle samples, rail hits)."""
        fw, ar = self.fw, self.fw.ar
        fw.win.n, fw.win_marks = n, marks
        if states is None:
            fw.win.mean = fw.win.s = ar.encode(0.0)
            fw.prod_mean = ar.encode(np.zeros((fw.n_prod, fw.batch)))
            return                      # the range lanes restart at their first sample
        fw.win.mean, fw.win.s = states[0]["mean"], states[0]["s"]
        if fw.n_prod:
            fw.prod_mean = states[1]["mean"]
        if fw.n_range:
            fw.eps_hi, fw.eps_lo = states[-1]["hi"], states[-1]["lo"]

    def _lanes(self, kernel, x, n0: int, state) -> dict:
        """A window segment (L, *lanes) of one lane kernel (Welford, mean or range) from count
        ``n0`` and ``state`` words, or from the cleared accumulators (None); the state after
        it."""
        count = np.arange(n0 + 1, n0 + len(x) + 1)
        per_sample = {"inv_n": lambda: window_inverse(count, ar=self.fw.ar),
                      "first": lambda: window_first(count, ar=self.fw.ar)}
        inputs = {"x": x}
        for name in kernel.input_spec.keys() - {"x"}:
            v = np.asarray(per_sample[name]())
            inputs[name] = np.broadcast_to(v.reshape((len(x),) + (1,) * (x.ndim - 1)), x.shape)
        res = kernel.run(inputs, state, engine=self.engine)
        self.fw.ar.events.update(res.events)
        return res.state

    def _stateless(self, cycles, name, kernel, inputs: dict) -> list:
        """An elementwise kernel's tape over the block: its output words, in order, and each
        step charged its path's cycles."""
        res = kernel.run(inputs, {}, engine=self.engine)
        self._paths(cycles, name, kernel, res, Counter())
        return [res.outputs[f"w{j}"] for j in range(len(res.outputs))]

    # ---- accounting ---------------------------------------------------------------------------
    def _vector(self, cycles, name, fn, *args, inline: bool = False, **kw):
        """One vectorized pass of kernel ``name`` over the block's samples, charged as
        ``len(cycles)`` calls; ``fn`` None: ``args[0]`` is the kernel's fixed mix.  Adds one
        call's cycles to ``cycles``; returns what ``fn`` returned."""
        fw = self.fw
        fw._cycles = 0
        if fn is None:
            result = fw._charge(name, args[0], inline=True, calls=len(cycles))
        else:
            result = fw._kernel(name, fn, *args, inline=inline, calls=len(cycles), **kw)
        cycles += fw._cycles
        return result

    def _paths(self, cycles, name, kernel, res, extra) -> None:
        """Charge each step the price of the path it took (over a batch: the costliest
        stream's) plus the fixed mix ``extra``; events of the run into the firmware's."""
        ledger, fw = self.fw.ledger, self.fw
        price = np.array([ledger.price(name, Counter(mix) + extra) for mix in kernel.path_counts])
        per = price[res.leaf.reshape(len(res.leaf), -1)].max(axis=1)
        stats = ledger.kernels.setdefault(name, KernelStats())
        for v, c in zip(*np.unique(per, return_counts=True)):
            stats.add(int(v), int(c))
        cycles += per
        fw.ar.events.update(res.events)


@lru_cache(maxsize=32)
def _coefficients_kernel(omega_s: float, fmt: str) -> CompiledKernel:
    """program.ct_coefficients traced for ``fmt``: inputs t{probe}.{j} (theta words), outputs
    w0..w4 (omega01, omega02, xi1, xi2, e)."""
    def step(ar, s, x):
        thetas = [[x[f"t{i}.{j}"] for j in range(rm.CT_DIM)] for i in (0, 1)]
        return {}, {f"w{j}": w for j, w in
                    enumerate(ct_coefficients(thetas, omega_s=omega_s, ar=ar))}
    return compile_step(step, fmt, {}, {f"t{i}.{j}": "word" for i in (0, 1)
                                       for j in range(rm.CT_DIM)})


@lru_cache(maxsize=32)
def _orders_kernel(fmt: str, orders: tuple) -> CompiledKernel:
    """dsp.orders.order_products of ``orders`` traced for ``fmt``: inputs y1, y2, phi (and the
    ½X angle ``half`` with ½X) (words), outputs w0.. (the products' words)."""
    names = ("y1", "y2", "phi") + (("half",) if 0.5 in orders else ())

    def step(ar, s, x):
        return {}, {f"w{j}": w for j, w in enumerate(order_products(
            x["y1"], x["y2"], x["phi"], ar=ar, orders=orders, half=x.get("half")))}
    return compile_step(step, fmt, {}, {k: "word" for k in names})
