"""The sample ISR of :class:`firmware_model.program.Firmware` run as compiled tapes, a block of
sample periods at a time (the 'interp' and 'codegen' engines).

The ISR tape (firmware_model.isr_tapes) runs the whole recursive part of the ISR in one compiled
pass over the block, the words flowing from kernel to kernel in registers of the generated code.
What is left outside is elementwise in time: the acquisition before the tape (one vectorized
pass of the counting arithmetic), 1/n and the first-sample flag of the window count (a table of
the window's length), the rail counts, and the window ends after it: window_finish, amplitudes
and the SONFIN recall as the window-end tape over the block's window ends (run by the
interpreter: traced once per tables image, nothing to compile; float64, whose exp has no
compiled executor, calls Firmware.finish_windows, one vectorized pass of the counting
arithmetic), then the class index, the decision and the host link as on the counting path.
The samples before the end of the settling time run the settling tape, always in the
interpreter.

Cycles: every path of the tape (an RLS reset is a path of its own) keeps its counts per kernel
section, each priced once by the Ledger; a period costs the sum over its kernels -- per stream;
over a batch, the stream that spent the most.  For one stream the result equals the counting
path's record for record and cycle for cycle (tests/test_compiled_isr.py); formats c3x, float64
and ieee32 (the fixed-point formats have no compiled executor and step the counting path).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from dsp.formats import make_arith
from dsp.keyphasor import KeyphasorState
from dsp.sonfin import class_index
from dsp.trace.compiled_chain import KEYPHASOR_WORDS, chain_state, chain_words
from dsp.trace.interp import AUTO_CODEGEN_SAMPLES, FORMATS, CompiledKernel
from dsp.window_stats import WindowState, window_first, window_inverse
from firmware_model.accounting import KernelStats
from firmware_model.hostlink import record_words
from firmware_model.isr_tapes import band_names, ends_tape, isr_tape, lanes
from firmware_model.program import ISR_CONTEXT, Firmware, WindowOut
from firmware_model.undecided import RAILS_MIX

__all__ = ["CompiledIsr", "compiled_formats", "tape_state"]


def compiled_formats() -> tuple[str, ...]:
    """Number formats the compiled ISR runs (the others step the counting path)."""
    return tuple(FORMATS)


def tape_state(fw: Firmware, tape) -> dict:
    """The firmware's state words as ``tape``'s state inputs: keyphasor, chain, band lanes,
    window lanes (those the tape takes)."""
    state = {f: getattr(fw.kp, f) for f in KEYPHASOR_WORDS}
    if fw.fdi.signal:
        state["parity"] = fw.kp_parity
    state.update(chain_words(fw.chain))
    state.update(zip(band_names(fw), [w for pair in fw.band for w in pair]))
    for name, words in lanes(fw).items():
        state.update({f"{name}{j}": w for j, w in
                      enumerate(np.broadcast_to(words, (len(words), fw.batch)))
                      } if len(words) else {})
    return {k: v for k, v in state.items() if k in tape.state_spec}


class CompiledIsr:
    """Runs blocks of samples through a :class:`Firmware` (its state, ledger and events).

    Parameters
    ----------
    fw : Firmware
        Attached to its ledger; its format must be one of :func:`compiled_formats`.
    engine : str
        How the tape runs (dsp.trace.interp): 'codegen', 'interp', or 'auto': machine code when
        cached or once ``expected`` plus the samples x streams run so far reach
        AUTO_CODEGEN_SAMPLES.
    expected : int
        Samples x streams the caller expects to run (a hint for 'auto').
    """

    def __init__(self, fw: Firmware, *, engine: str = "auto", expected: int = 0,
                 regions=None) -> None:
        if fw.fmt not in FORMATS:
            raise ValueError(f"no compiled ISR for format {fw.fmt!r} (compiled: {FORMATS})")
        if engine not in ("auto", "codegen", "interp", "iss"):
            raise ValueError(f"engine {engine!r}; expected 'auto', 'codegen', 'interp' or 'iss'")
        if engine == "iss" and fw.fmt != "c3x":
            raise ValueError(f"the iss engine runs C3x machine code: format c3x, not {fw.fmt!r}")
        self.fw, self.streamed, self.choice = fw, expected, engine
        self.head, self.tape = (isr_tape(fw, settled) for settled in (False, True))
        self.ends = ends_tape(fw)
        self.on_iss = engine == "iss"
        if self.on_iss:
            from firmware_model.iss_engine import IssTape  # the assembler and the ISS
            self.head, self.tape, self.ends = (IssTape(t, regions, onchip=t is self.tape)
                                               for t in (self.head, self.tape, self.ends))
        self.iss_delta: np.ndarray | None = None
        """With the iss engine, per period of the last block: the ISS's cycles for the tapes'
        code minus the modelled schedule's for the same kernels."""
        self.iss_window_end: np.ndarray | None = None
        """With the iss engine, per period of the last block: the window end's cycles (its tape
        as the ISS counts it, the host link and decision as modelled), 0 where none ends."""
        fw.ar.reset_counts()
        self.inv = window_inverse(np.arange(1, fw.win.n_window + 1), ar=fw.ar)  # 1/n by count
        fw.ar.reset_counts()
        window_inverse(1, ar=fw.ar)
        if fw.n_range or fw.n_prod:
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
        self.iss_delta, self.iss_window_end = (np.zeros(n, np.int64) if self.on_iss else None
                                               for _ in range(2))
        self._vector(cycles, "isr", None, ISR_CONTEXT)
        if fw.adc is not None:
            self._vector(cycles, "adc", None, {"LDI": 2})
        x = self._vector(cycles, "acquire", fw._acquire_words, y1, y2, timing)
        inputs = {"pulse": pulse, "delta": x["delta"], "y1": x["y1"], "y2": x["y2"]}
        start = min(max(fw.settle - fw.k, 0), n)
        if start:                                      # the settling time: no window yet
            self._run(self.head, {k: v[:start] for k, v in inputs.items()}, cycles[:start],
                      "interp", None if self.iss_delta is None else self.iss_delta[:start])
        outs = []
        if start < n:
            count = (fw.win.n + np.arange(n - start)) % fw.win.n_window + 1
            shape = (n - start, fw.batch)
            inputs = {k: v[start:] for k, v in inputs.items()}
            inputs["inv_n"] = np.broadcast_to(self.inv[count - 1][:, None], shape)
            inputs["first"] = np.broadcast_to((count == 1)[:, None], shape)
            no_angle, res = self._run(self.tape, inputs, cycles[start:], engine,
                                      None if self.iss_delta is None else self.iss_delta[start:])
            if fw.adc is not None:              # the rail counts, every sample in a window
                price = fw.ledger.price("rails", RAILS_MIX)
                fw.ledger.kernels.setdefault("rails", KernelStats()).add(price, n - start)
                cycles[start:] += price
            marks = fw.window_marks(no_angle, y1[start:], y2[start:])
            outs = self._windows(res, count, marks, start, cycles)
        fw.k += n
        return cycles, outs

    def _run(self, tape: CompiledKernel, inputs: dict, cycles, engine: str, delta=None):
        """The ISR tape over ``inputs`` from the firmware's state, which it leaves updated:
        each period charged its kernels' cycles (on the ISS, ``delta`` gets the ISS's count
        minus that); returns (no-valid-angle flags (K, B), the run)."""
        fw, ledger = self.fw, self.fw.ledger
        band = band_names(fw)
        res = tape.run(inputs, tape_state(fw, tape), engine=engine)
        fw.kp = KeyphasorState(*(res.state[f] for f in KEYPHASOR_WORDS))
        if fw.fdi.signal:
            fw.kp_parity = res.state["parity"]
        fw.chain = chain_state(res.state, fw.chain)
        fw.band = [[res.state[band[2 * i]], res.state[band[2 * i + 1]]]
                   for i in range(len(fw.band))]
        leaf = res.leaf.reshape(len(cycles), -1)
        modelled = np.zeros(len(cycles), np.int64)
        for name in tape.section_counts[0]:
            extra = self.once if name == "window" else Counter()
            price = np.array([ledger.price(name, Counter(sec[name]) + extra)
                              for sec in tape.section_counts])
            per = price[leaf].max(axis=1)
            stats = ledger.kernels.setdefault(name, KernelStats())
            for v, c in zip(*np.unique(per, return_counts=True)):
                stats.add(int(v), int(c))
            modelled += per
        cycles += modelled
        if delta is not None:
            delta += res.cycles.reshape(len(cycles), -1).max(axis=1) - modelled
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
                for name, w in lanes(fw).items()}
        if win.n:                                       # the open window's accumulators
            win.mean, win.s = np.stack(rows["win.m"]), np.stack(rows["win.s"])
            if fw.n_prod:
                fw.prod_mean = np.stack(rows["win.p"])
            if fw.n_moment:
                fw.moment_mean = fw.moments_from(np.stack(rows["win.b"]))
        else:
            win.mean = win.s = fw.ar.encode(0.0)
            fw.prod_mean = fw.ar.encode(np.zeros((fw.n_prod, fw.batch)))
            fw.moment_mean = fw.moments_from(fw.ar.encode(np.zeros((fw.n_moment, fw.batch))))
        if fw.n_range:
            fw.eps_hi, fw.eps_lo = np.stack(rows["win.hi"]), np.stack(rows["win.lo"])
        if fw.n_prod:                                   # the DC references run on
            fw.offsets = np.stack(rows["win.o"])
        if not len(ends):
            return []
        at = {name: np.stack([res.outputs[f"{name}{j}"][ends] for j in range(len(w))])
              for name, w in lanes(fw).items() if len(w)}          # (L, W, B)
        fw._cycles = 0
        if self.ends is None:
            feats, scores, decision = fw.finish_windows(
                WindowState(n_w, n_w, at["win.m"], at["win.s"]),
                at["win.p"] if fw.n_prod else fw.prod_mean,
                at.get("win.hi"), at.get("win.lo"), at.get("win.b"), calls=len(ends))
        else:
            feats, scores, decision = self._finish(at, start + ends)
        outs = fw.window_outs(feats, scores, decision, np.stack(flags))
        cycles[start + ends] += fw._cycles          # a window end: one call of each end kernel
        if self.iss_window_end is not None:
            self.iss_window_end[start + ends] += fw._cycles
        return [(start + int(k), out) for k, out in zip(ends, outs)]

    def _finish(self, at: dict, periods) -> tuple:
        """Firmware.finish_windows of the W window ends in ``at`` (lane -> (L, W, B) words) by
        the window-end tape: each end kernel charged its section's counts as W calls, the host
        link as there (on the ISS, the block's ``periods`` that end them get the ISS's count
        minus that in ``iss_delta``); the class index by dsp.sonfin's argmax (the chip's
        compares) on the score words, uncharged (the recall's section holds its CMPF, LDFcond,
        LDIcond)."""
        fw, tape = self.fw, self.ends
        inputs = {f"{lane.removeprefix('win.')}{j}": words[j] for lane, words in at.items()
                  for j in range(len(words))}
        res = tape.run({k: inputs[k] for k in tape.input_spec}, {}, engine="interp")
        calls = len(at["win.m"][0])
        modelled = sum(fw._charge(name, counts, calls=calls)
                       for name, counts in tape.section_counts[0].items())
        if self.iss_delta is not None:
            counted = res.cycles.reshape(calls, -1).max(axis=1) - modelled
            self.iss_delta[periods] += counted
            self.iss_window_end[periods] += counted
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
