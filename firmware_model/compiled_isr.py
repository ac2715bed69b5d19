"""The sample ISR of :class:`firmware_model.program.Firmware` as one compiled tape per sample
period, a block of periods at a time.

The tape is traced once from the same kernels and program helpers :meth:`Firmware.sample`
calls -- keyphasor (and the ½X angle), the keyphasor's words, the chain (its sin/cos of phi
kept for the orders), the coefficients, the order products and every window lane (Welford for
the coefficients and the signal lanes, the mean for the order products, max/min for the
residuals) -- so one compiled pass over the block runs the whole recursive part of the ISR, the
words flowing from kernel to kernel in registers of the generated code.  What is left outside
is elementwise in time: the acquisition before the tape (one vectorized pass of the counting
arithmetic), 1/n and the first-sample flag of the window count (a table of the window's
length), the rail counts, and the window ends after it: window_finish, amplitudes and the
SONFIN recall as a second traced tape over the block's window ends (:func:`ends_tape`, run by
the interpreter: traced once per tables image, nothing to compile; float64, whose exp has no
compiled executor, calls Firmware.finish_windows, one vectorized pass of the counting
arithmetic), then the class index, the decision and the host link as on the counting path.

Window ends inside the tape: each sample outputs the lanes' accumulators, the host reads them
at the samples that end a window; the window's first sample restarts them from the cleared
words (``ar.restart``: charged nothing -- the firmware's clearing is charged at the window end,
as on the counting path).  The samples before the end of the settling time (once per run) run
a second tape of the same step without the window part, always in the interpreter.

Cycles: ``ar.section`` marks each kernel's part of the tape, every path (an RLS reset is a path
of its own) keeps its counts per kernel, each priced once by the Ledger; a period costs the sum
over its kernels -- per stream; over a batch, the stream that spent the most.  For one stream
the result equals the counting path's record for record and cycle for cycle
(tests/test_compiled_isr.py); formats c3x, float64 and ieee32 (the fixed-point formats have no
compiled executor and step the counting path).  The same tape's sections, and one trace of the
window ends, are the instruction streams of the ledger's modelled schedules
(:func:`model_schedules`, firmware_model.schedule), given at attach time to every engine.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

import numpy as np

from dsp.arith import make_arith
from dsp.chain import ct_init, dt_init
from dsp.chain_fast import (KEYPHASOR_WORDS, chain_rebuild, chain_spec, chain_state, chain_words,
                            keyphasor_spec, keyphasor_traced)
from dsp.keyphasor import KeyphasorState
from dsp.sonfin import class_index, sonfin_recall
from dsp.trace import Sym, trace_paths
from dsp.trace_exec import AUTO_CODEGEN_SAMPLES, FORMATS, CompiledKernel, compile_step
from dsp.window_stats import (WindowState, mean_update, range_update, welford_update,
                              window_finish, window_first, window_inverse)
from firmware_model.accounting import KernelStats, expand
from firmware_model.hostlink import record_words
from firmware_model.program import ISR_CONTEXT, Firmware, WindowOut, ct_coefficients
from firmware_model import fixed_streams
from firmware_model.schedule import EXTERNAL, ONCHIP, schedule, traced, traced_stream
from firmware_model.undecided import RAILS_MIX

__all__ = ["CompiledIsr", "compiled_formats", "model_schedules", "ends_tape", "ENDS_FORMATS"]


def compiled_formats() -> tuple[str, ...]:
    """Number formats the compiled ISR runs (the others step the counting path)."""
    return tuple(FORMATS)



_TAPES: dict = {}           # (tables' settings, format, settled) -> the traced ISR tape
_SCHEDULES: dict = {}       # _schedule_key -> each kernel's (base, modelled cycles)
_SCHEDULES_KEPT = 16        # the most recent firmwares' schedules (a tables image each)
_ENDS: dict = {}            # the tables' key -> the window ends' traced tape (ends_tape)
ENDS_FORMATS = ("c3x", "ieee32")
"""Formats whose window ends run as a traced tape (float64's exp, log and asinh are numpy's:
no compiled executor; its window ends stay on the counting path)."""


class CompiledIsr:
    """Runs blocks of samples through a :class:`Firmware` (its state, ledger and events).

    Parameters
    ----------
    fw : Firmware
        Attached to its ledger; its format must be one of :func:`compiled_formats`.
    engine : str
        How the tape runs (dsp.trace_exec): 'codegen', 'interp', or 'auto': machine code when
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
        self.head, self.tape = (isr_tape(fw, settled) for settled in (False, True))
        self.ends = ends_tape(fw)
        fw.ar.reset_counts()
        self.inv = window_inverse(np.arange(1, fw.win.n_window + 1), ar=fw.ar)  # 1/n by count
        fw.ar.reset_counts()
        window_inverse(1, ar=fw.ar)
        if fw.n_range:
            window_first(1, ar=fw.ar)
        self.once = Counter(fw.ar.counts)   # the window's count, 1/n (first flag), per sample

    def block(self, y1, y2, pulse, timing) -> tuple[np.ndarray, list[tuple[int, WindowOut]]]:
        """Samples (K, B) through the ISR; returns each period's sample-ISR cycles (K,) and the
        window outputs, each with the block index of the sample that ended it."""
        fw, n = self.fw, len(y1)
        engine = self.choice if self.choice != "auto" else \
            "codegen" if self.streamed >= AUTO_CODEGEN_SAMPLES else "auto"
        self.streamed += n * fw.batch
        cycles = np.zeros(n, np.int64)
        self._vector(cycles, "isr", None, ISR_CONTEXT)
        if fw.adc is not None:
            self._vector(cycles, "adc", None, {"LDI": 2})
        x = self._vector(cycles, "acquire", fw._acquire_words, y1, y2, timing)
        inputs = {"pulse": pulse, "delta": x["delta"], "y1": x["y1"], "y2": x["y2"]}
        start = min(max(fw.settle - fw.k, 0), n)
        if start:                                      # the settling time: no window yet
            self._run(self.head, {k: v[:start] for k, v in inputs.items()}, cycles[:start],
                      "interp")
        outs = []
        if start < n:
            count = (fw.win.n + np.arange(n - start)) % fw.win.n_window + 1
            shape = (n - start, fw.batch)
            inputs = {k: v[start:] for k, v in inputs.items()}
            inputs["inv_n"] = np.broadcast_to(self.inv[count - 1][:, None], shape)
            inputs["first"] = np.broadcast_to((count == 1)[:, None], shape)
            no_angle, res = self._run(self.tape, inputs, cycles[start:], engine)
            if fw.adc is not None:              # the rail counts, every sample in a window
                price = fw.ledger.price("rails", RAILS_MIX)
                fw.ledger.kernels.setdefault("rails", KernelStats()).add(price, n - start)
                cycles[start:] += price
            marks = fw.window_marks(no_angle, y1[start:], y2[start:])
            outs = self._windows(res, count, marks, start, cycles)
        fw.k += n
        return cycles, outs

    def _run(self, tape: CompiledKernel, inputs: dict, cycles, engine: str):
        """The ISR tape over ``inputs`` from the firmware's state, which it leaves updated:
        each period charged its kernels' cycles; returns (no-valid-angle flags (K, B), the
        run)."""
        fw, ledger = self.fw, self.fw.ledger
        state = {f: getattr(fw.kp, f) for f in KEYPHASOR_WORDS}
        if fw.fdi.signal:
            state["parity"] = fw.kp_parity
        state.update(chain_words(fw.chain))
        for name, words in _lanes(fw).items():
            state.update({f"{name}{j}": w for j, w in
                          enumerate(np.broadcast_to(words, (len(words), fw.batch)))
                          } if len(words) else {})
        res = tape.run(inputs, {k: v for k, v in state.items() if k in tape.state_spec},
                       engine=engine)
        fw.kp = KeyphasorState(*(res.state[f] for f in KEYPHASOR_WORDS))
        if fw.fdi.signal:
            fw.kp_parity = res.state["parity"]
        fw.chain = chain_state(res.state, fw.chain)
        leaf = res.leaf.reshape(len(cycles), -1)
        for name in tape.section_counts[0]:
            extra = self.once if name == "window" else Counter()
            price = np.array([ledger.price(name, Counter(sec[name]) + extra)
                              for sec in tape.section_counts])
            per = price[leaf].max(axis=1)
            stats = ledger.kernels.setdefault(name, KernelStats())
            for v, c in zip(*np.unique(per, return_counts=True)):
                stats.add(int(v), int(c))
            cycles += per
        fw.ar.events.update(res.events)
        flags = [np.asarray(res.outputs[f], dtype=bool).reshape(len(cycles), fw.batch)
                 for f in ("lost", "valid")]
        return fw.note_lost(*flags), res

    def _windows(self, res, count, marks, start, cycles) -> list[tuple[int, WindowOut]]:
        """The window ends of a tape run from block index ``start`` on: the samples whose
        ``count`` fills the window, each window's marks (no valid angle, rail hits;
        Firmware.window_marks (K', M, B)); the window left open is the firmware's again."""
        fw, win = self.fw, self.fw.win
        n_w = win.n_window
        ends = np.flatnonzero(count == n_w)
        total = np.concatenate([np.zeros_like(marks[:1]), np.cumsum(marks, 0)])
        cuts = np.concatenate([[0], ends + 1])
        flags = [total[b] - total[a] for a, b in zip(cuts[:-1], cuts[1:])]
        if len(ends):
            flags[0] = flags[0] + fw.win_marks
            fw.win_marks = total[-1] - total[cuts[-1]]
        else:
            fw.win_marks = fw.win_marks + total[-1]
        win.n = int(count[-1]) % n_w
        rows = {name: [res.state[f"{name}{j}"] for j in range(len(w))]
                for name, w in _lanes(fw).items()}
        if win.n:                                       # the open window's accumulators
            win.mean, win.s = np.stack(rows["win.m"]), np.stack(rows["win.s"])
            if fw.n_prod:
                fw.prod_mean = np.stack(rows["win.p"])
        else:
            win.mean = win.s = fw.ar.encode(0.0)
            fw.prod_mean = fw.ar.encode(np.zeros((fw.n_prod, fw.batch)))
        if fw.n_range:
            fw.eps_hi, fw.eps_lo = np.stack(rows["win.hi"]), np.stack(rows["win.lo"])
        if not len(ends):
            return []
        at = {name: np.stack([res.outputs[f"{name}{j}"][ends] for j in range(len(w))])
              for name, w in _lanes(fw).items() if len(w)}          # (L, W, B)
        fw._cycles = 0
        if self.ends is None:
            feats, scores, decision = fw.finish_windows(
                WindowState(n_w, n_w, at["win.m"], at["win.s"]),
                at["win.p"] if fw.n_prod else fw.prod_mean,
                at.get("win.hi"), at.get("win.lo"), calls=len(ends))
        else:
            feats, scores, decision = self._finish(at)
        outs = fw.window_outs(feats, scores, decision, np.stack(flags))
        cycles[start + ends] += fw._cycles          # a window end: one call of each end kernel
        return [(start + int(k), out) for k, out in zip(ends, outs)]

    def _finish(self, at: dict) -> tuple:
        """Firmware.finish_windows of the W window ends in ``at`` (lane -> (L, W, B) words) by
        the window-end tape: each end kernel charged its section's counts as W calls, the host
        link as there; the class index by dsp.sonfin's argmax (the chip's compares) on the
        score words, uncharged (the recall's section holds its CMPF, LDFcond, LDIcond)."""
        fw, tape = self.fw, self.ends
        inputs = {f"{lane.removeprefix('win.')}{j}": words[j] for lane, words in at.items()
                  for j in range(len(words))}
        res = tape.run({k: inputs[k] for k in tape.input_spec}, {}, engine="interp")
        calls = len(at["win.m"][0])
        for name, counts in tape.section_counts[0].items():
            fw._charge(name, counts, calls=calls)
        fw.ar.events.update(res.events)
        ar, out = fw.ar, res.outputs
        feats = np.stack([np.asarray(ar.decode(out[f"f{i}"]), dtype=np.float64)
                          for i in range(sum(n.startswith("f") for n in out))], axis=-1)
        if fw.net is None:
            return feats, None, None
        words = [out[f"score{o}"] for o in range(len(fw.net.labels))]
        scores = np.stack([np.asarray(ar.decode(w), dtype=np.float64) for w in words], -1)
        decision = np.asarray(class_index(make_arith(fw.fmt), words), dtype=np.int64)
        fw._charge("hostlink", {"STI": record_words(0, 0),
                                "STF": len(words) + len(fw.tables.selection.indices)},
                   calls=calls)
        return feats, scores, np.broadcast_to(decision, feats.shape[:-1])

    # ---- accounting ---------------------------------------------------------------------------
    def _vector(self, cycles, name, fn, *args, **kw):
        """One vectorized pass of kernel ``name`` over the block's samples, charged as
        ``len(cycles)`` calls; ``fn`` None: ``args[0]`` is the kernel's fixed mix.  Adds one
        call's cycles to ``cycles``; returns what ``fn`` returned."""
        fw = self.fw
        fw._cycles = 0
        if fn is None:
            result = fw._charge(name, args[0], calls=len(cycles))
        else:
            result = fw._kernel(name, fn, *args, calls=len(cycles), **kw)
        cycles += fw._cycles
        return result


def model_schedules(fw: Firmware) -> None:
    """Give ``fw``'s ledger the modelled schedule of each kernel (:func:`_modelled`), built
    once per process for each firmware that would build the same ones (:func:`_schedule_key`):
    a replay pays the tracing and scheduling once, not at every run."""
    key = _schedule_key(fw)
    if key not in _SCHEDULES:
        if len(_SCHEDULES) >= _SCHEDULES_KEPT:
            _SCHEDULES.pop(next(iter(_SCHEDULES)))       # the oldest
        _SCHEDULES[key] = _modelled(fw)
    for name, (base, cycles) in _SCHEDULES[key].items():
        fw.ledger.model(name, base, cycles)


def _schedule_key(fw: Firmware) -> tuple:
    """Everything :func:`_modelled` reads: the tables' settings and format (the traced tape),
    where each kernel's memory operands are, the quantized network and the selected features
    (the window ends' trace: its structure, its constants), the front end (the acquire and
    decision mixes)."""
    mem = tuple(sorted((k, *(_mem(fw, k, of) for of in _OPERANDS)) for k in fw.ledger.homes))
    fixed = (tuple(sorted(fw.acquire_counts().items())), fw.adc is not None)
    return fw.fdi, fw.fmt, mem, _net_key(fw), fixed


def _net_key(fw: Firmware):
    """The quantized network (a digest) and the selected features, None without tables."""
    return None if fw.net is None else (fw.net_digest, tuple(fw.tables.selection.indices))


def _modelled(fw: Firmware) -> dict:
    """The modelled schedule of each kernel, name -> (base, cycles) (accounting.Ledger.model):
    the traced ones from the settled ISR tape (keyphasor, chain, coefficients, orders, window
    with its count and 1/n: the root path's sections) and the window ends
    (:func:`_window_ends`), the fixed ones (acquire, decision) from their instruction streams
    (firmware_model.fixed_streams); memory operands where the array they touch is placed (a
    kernel's own words: its scratch array's region where the ledger has one, the recall's
    ``sonfin_scratch``, else its home array's; its constants: its home array's, the recall's
    tables; schedule.traced_stream), the recall's loops over the tables' counts
    (:func:`_table_counts`), for every engine alike."""
    out = {}
    tape = isr_tape(fw, True).paths[0]
    for root in (tape, *_window_ends(fw)):
        counts, spans = root.sections(), root.section_ops()
        for name, span in spans.items():
            if name:
                mem, const_mem, lit_mem = (_mem(fw, name, of) for of in _OPERANDS)
                trips = _table_counts(fw) if name == "sonfin" else frozenset()
                before, once = _window_once(fw, tape, mem) if name == "window" else ((), {})
                base, sched = traced(root, span, counts[name] + Counter(once), mem, expand,
                                     trips, before, const_mem, lit_mem)
                out[name] = (base, sched.cycles)
    fixed = {"acquire": (fixed_streams.acquire(_mem(fw, "acquire")), fw.acquire_counts())}
    if fw.net is not None:
        fixed["decision"] = (fixed_streams.decision(_mem(fw, "decision"),
                                                    rails=fw.adc is not None,
                                                    flat=fw.fdi.signal), fw.decision_counts())
    for name, (stream, charged) in fixed.items():
        if fixed_streams.mix(stream) != charged:
            raise ValueError(f"{name}: the stream's mix {dict(fixed_streams.mix(stream))} is "
                             f"not the charged {dict(charged)} (firmware_model.fixed_streams)")
        out[name] = (charged, schedule(stream).cycles)
    return out


_OPERANDS = ("scratch", "home", "literals")
"""The memory operands of a kernel by where they live: its own stored words, the words it
reads from its home (the recall's tables), the code's literal constants."""


def _mem(fw: Firmware, kernel: str, of: str = "home") -> str:
    """Where ``kernel``'s memory operands ``of`` (_OPERANDS) are, as a region kind: its home
    array's; its own stored words at its scratch region where it has one (accounting.Ledger's
    ``scratch``: the recall's ``sonfin_scratch``), its literal constants at its literals
    region where it has one (the recall's ``sonfin_constants``), else the home's."""
    home = fw.ledger.homes.get(kernel)
    if of != "home":
        home = getattr(fw.ledger, of).get(kernel, home)
    return EXTERNAL if home is not None and home.kind == "external" else ONCHIP


def _window_once(fw: Firmware, tape, mem: str) -> tuple[list, Counter]:
    """The window's once-per-sample part as instructions ahead of its lanes, and their counts:
    the count's ADDI and first-sample CMPI (fixed_streams.window_count) into the tape's
    ``first``, then 1/n (window_inverse's FLOAT and recip, traced) into its ``inv_n``."""
    def step(ar, s, x):
        return {}, {"inv": ar.recip(ar.float_(x["n"]))}

    path = trace_paths(step, make_arith(fw.fmt), {}, {"n": "int"})[0][0]
    stream, _ = traced_stream(path, [(0, len(path.ops))], mem, expand)
    n, inv = ("i", path.inputs["n"]), path.outputs["inv"][:2]
    names = {n: "n", inv: ("v", tape.inputs["inv_n"])}
    rename = lambda vals: tuple(names.get(v, ("once", v)) for v in vals)   # noqa: E731
    first = ("i", tape.inputs["first"]) if fw.n_range else None
    count = fixed_streams.window_count(mem, "n", first)
    return count + [replace(i, dst=rename(i.dst), src=rename(i.src)) for i in stream], \
        path.counts + fixed_streams.mix(count)


def _table_counts(fw: Firmware) -> frozenset:
    """The loop counts of the SONFIN recall: n inputs, M functions, R rules, O outputs."""
    net = fw.tables.network
    return frozenset({net.n_inputs, len(net.mf_centre), net.n_rules, net.n_outputs})


def _window_ends(fw: Firmware) -> list:
    """The window-end kernels traced as Firmware.finish_windows calls them (window_finish of
    every lane, amplitudes, SONFIN recall), one section each: their root paths (the window-end
    tape's where the format has one)."""
    tape = ends_tape(fw)
    if tape is not None:
        return tape.paths[:1]
    return [trace_paths(_ends_step(fw), make_arith(fw.fmt), {}, _ends_inputs(fw))[0][0]]


def _ends_inputs(fw: Firmware) -> dict:
    """The window-end step's inputs: each lane's accumulator words at the window's end, named
    as the tape's lanes (_lanes) without their ``win.`` prefix."""
    return {f"{k}{j}": "word" for k, n in (("m", fw.n_coef), ("s", fw.n_coef), ("p", fw.n_prod),
                                           ("hi", fw.n_range), ("lo", fw.n_range))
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
            words += fw._amplitudes(prods, means[m:], stds[m:], *rng, ar=ar)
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
    key = (fw.fdi, fw.fmt, _net_key(fw))
    if key not in _ENDS:
        if len(_ENDS) >= _SCHEDULES_KEPT:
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


def _lanes(fw: Firmware) -> dict:
    """The window's lane accumulators by tape name: Welford mean and S (``win.m``, ``win.s``:
    C lanes), the order products' means (``win.p``), the range (``win.hi``, ``win.lo``)."""
    c = fw.n_coef
    return {"win.m": np.broadcast_to(fw.win.mean, (c, fw.batch)),
            "win.s": np.broadcast_to(fw.win.s, (c, fw.batch)),
            "win.p": fw.prod_mean, "win.hi": fw.eps_hi, "win.lo": fw.eps_lo}


def isr_tape(fw: Firmware, settled: bool) -> CompiledKernel:
    """The ISR of ``fw``'s tables as one traced tape (traced once per settings and format):
    inputs pulse, delta, y1, y2 and, once ``settled``, the window count's ``inv_n`` and
    ``first``; state the keyphasor's, the chain's and (settled) the window lanes' words;
    outputs valid, lost and (settled) every lane's accumulators after the sample."""
    key = (fw.fdi, fw.fmt, settled)
    if key not in _TAPES:
        _TAPES[key] = _trace_isr(fw, settled)
    return _TAPES[key]


def _trace_isr(fw: Firmware, settled: bool) -> CompiledKernel:
    fs, half, ct = float(fw.fdi.fs), bool(fw.fdi.signal), fw.fdi.model == "ct"
    st0 = (ct_init if ct else dt_init)(fw.cfg, ar=make_arith(fw.fmt))
    zero = fw.ar.encode(0.0)
    lanes = {"win.m": fw.n_coef, "win.s": fw.n_coef, "win.p": fw.n_prod,
             "win.hi": fw.n_range, "win.lo": fw.n_range} if settled else {}

    def step(ar, s, x):
        ar.section("keyphasor")
        state, kp = keyphasor_traced(ar, s, x, fs=fs, half=half)
        words = fw.keyphasor_words(kp["phi"], kp["dphi"], kp["ddphi"], kp.get("half"), ar=ar)
        words.update(y1=x["y1"], y2=x["y2"])
        ar.section("chain")
        st = fw.chain_step(chain_rebuild(s, st0), words, ar=ar)
        state.update(chain_words(st))
        out = {"valid": kp["valid"], "lost": kp["lost"]}
        if not settled:
            return state, out
        coef = [w for r in st["rls"] for w in r.theta]
        if ct:
            ar.section("coefficients")
            coef = ct_coefficients([r.theta for r in st["rls"]], omega_s=fw.cfg.cutoff, ar=ar)
        if fw.fdi.signal:
            coef = coef + [x["y1"], x["y2"], *st["eps"]]
        prods = []
        if fw.n_prod:
            ar.section("orders")
            prods = fw.order_words(words, st["sc"], ar=ar)
        ar.section("window")
        first, inv = x["first"], x["inv_n"]
        new = {}
        for j, w in enumerate(coef):
            new[f"win.m{j}"], new[f"win.s{j}"] = welford_update(
                ar.restart(first, s[f"win.m{j}"], zero), ar.restart(first, s[f"win.s{j}"], zero),
                w, inv, ar=ar)
        for j, w in enumerate(prods):
            new[f"win.p{j}"] = mean_update(ar.restart(first, s[f"win.p{j}"], zero), w, inv,
                                           ar=ar)
        for j, w in enumerate(st["eps"][:fw.n_range]):
            new[f"win.hi{j}"], new[f"win.lo{j}"] = range_update(s[f"win.hi{j}"], s[f"win.lo{j}"],
                                                                w, first, ar=ar)
        state.update(new)
        return state, {**out, **new}

    spec = {**keyphasor_spec(fw.fmt, half), **chain_spec(st0)}
    spec.update({f"{name}{j}": ("word", zero) for name, n in lanes.items() for j in range(n)})
    inputs = {"pulse": "bool", "delta": "word", "y1": "word", "y2": "word"}
    if settled:
        inputs.update(inv_n="reg", first="bool")
    return compile_step(step, fw.fmt, spec, inputs)
