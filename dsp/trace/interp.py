"""The compiled executor of traced tapes (dsp.trace.tracer): one numba interpreter for every format.

:func:`compile_step` traces a kernel step (all its paths) and flattens the paths into one tape --
an int64 table ``(op, out, a, b, c, out2)`` with GUARD jumps and one END per path.
:meth:`CompiledKernel.run` loops over streams, samples and the tape in compiled code, carrying
the state slots from one sample to the next; each opcode runs its format's semantics (c3x: the
``dsp.formats.c3x.*_st`` kernels with their status bits; float64; ieee32: float32 arithmetic,
round to nearest-even), the rules of dsp.trace.semantics, which the generated engine
(dsp.trace.codegen) calls too.  Values of float formats travel as their float64 bit patterns in
the int64 slot file, so one interpreter (compiled once, cached) serves every tape and format.

Counts are the tape's: each END carries its path's static counts, the interpreter counts how
often each path ran per stream.  Events (V / UF flags, IEEE overflow to non-finite) are counted
per stream exactly where the counting path counts them.
"""

from __future__ import annotations

import os
from collections import Counter
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from dsp.formats import make_arith
from dsp.formats.base import Arith
from dsp.trace import semantics as sem
from dsp.trace.tracer import OPS, SIGNATURES, TraceError, trace_paths

__all__ = ["compile_step", "CompiledKernel", "RunResult", "FORMATS", "AUTO_CODEGEN_SAMPLES"]

FORMATS = ("c3x", "float64", "ieee32")
AUTO_CODEGEN_SAMPLES = 2_000_000      # samples x streams from which 'auto' compiles the tape


class RunResult:
    """Outputs (K, *batch) per name, final state (batch) per name, counts and events."""

    def __init__(self, outputs, state, path_counts, leaf_runs, events, leaf):
        self.outputs, self.state = outputs, state
        self._path_counts, self.leaf_runs = path_counts, leaf_runs
        self.events_per_stream = events
        self.leaf = leaf
        """(K, *batch) int: the path (leaf of the tree) each stream's step k took."""

    def counts(self, stream: int | None = None) -> Counter:
        """Instruction mix of one stream (``stream``), or summed over streams (None)."""
        runs = self.leaf_runs.sum(0) if stream is None else self.leaf_runs[stream]
        total = Counter()
        for mix, n in zip(self._path_counts, runs):
            for m, c in mix.items():
                total[m] += int(c * n)
        return total

    @property
    def events(self) -> Counter:
        """Events summed over streams, keys only for nonzero totals (as Arith.events)."""
        ov, uf = self.events_per_stream.sum(0)
        return Counter({k: int(v) for k, v in (("overflow", ov), ("underflow", uf)) if v})


class CompiledKernel:
    """A traced step, flattened and lowered for one format; :meth:`run` executes it compiled."""

    def __init__(self, step, target: Arith, state_spec: dict, input_spec: dict):
        if target.name not in FORMATS:
            raise TraceError(f"no compiled executor for format {target.name!r} ({FORMATS})")
        self.fmt, self.target = FORMATS.index(target.name), target
        self.state_spec, self.input_spec = dict(state_spec), dict(input_spec)
        paths = trace_paths(step, target, state_spec, input_spec)
        self.paths = [p for p, _, _ in paths]
        self._lower(paths, paths[0][0].pool)

    # ---- flattening ------------------------------------------------------------------------
    def _lower(self, paths, pool):
        nc = {f: len(pool.values[f]) for f in "vi"}
        glob = {f: (lambda s, f=f: s + nc[f] if s >= 0 else -1 - s) for f in "vi"}
        rows, entry, fixups = [], {}, []
        for leaf, (path, start, parent) in enumerate(paths):
            if parent is not None:
                entry[(id(parent[0]), parent[1])] = len(rows)
            for at in range(start, len(path.ops)):
                name, outs, ins, imm = path.ops[at]
                if name in ("EXP", "LOG", "ASINH") and self.fmt == 1:
                    raise TraceError(f"float64 {name}: numpy's routine is not libm's (bits "
                                     "differ); no compiled executor")
                out_k, in_k = SIGNATURES[name]
                row = [OPS[name], 0, 0, 0, 0, 0]
                for j, (s, f) in enumerate(zip(ins, in_k)):
                    row[2 + j] = glob[f](s)
                for j, (s, f) in enumerate(zip(outs, out_k)):
                    row[1 if j == 0 else 5] = glob[f](s)
                if name in ("IAND", "ASH"):
                    row[3] = imm
                if name == "GUARD":
                    fixups.append((len(rows), (id(path), at)))
                rows.append(row)
            rows.append([OPS["END"], 0, leaf, 0, 0, 0])
        for r, key in fixups:
            rows[r][3] = entry[key]
        self.tape = np.array(rows, dtype=np.int64).reshape(-1, 6)
        size = {f: nc[f] + max(p.n[f] for p in self.paths) for f in "vi"}
        self.v0, self.i0 = np.zeros(size["v"], np.int64), np.zeros(size["i"], np.int64)
        self.v0[:nc["v"]], self.i0[:nc["i"]] = pool.values["v"], pool.values["i"]
        root = self.paths[0]
        self._state = _split(self.state_spec, root.state_in, glob)
        self._inputs = _split(self.input_spec, root.inputs, glob)
        self.output_kinds = {n: k for n, (_, _, k) in root.outputs.items()}
        self._leaf_state = [np.array([[glob[f](p.state_out[n][1]) for n in names]
                                      for p in self.paths], np.int64).reshape(len(self.paths), -1)
                            for f, names in zip("vi", self._state[2])]
        self._leaf_out = []
        for f in "vi":
            names = [n for n, (ff, _, _) in root.outputs.items() if ff == f]
            self._leaf_out.append((names, np.array([[glob[f](p.outputs[n][1]) for n in names]
                                                    for p in self.paths], np.int64)
                                   .reshape(len(self.paths), -1)))
        self.path_counts = [p.counts for p in self.paths]
        self.section_counts = [p.sections() for p in self.paths]
        """Per path: {section (dsp.trace.tracer ``ar.section``; '' before the first): counts}."""
        self.tree, self.pool = paths, pool
        self.state_names, self.input_names = self._state[2], self._inputs[2]
        self.output_slots = self._leaf_out

    @property
    def state_slots(self):
        """Per file (v, i): the slots a step reads the state from, in ``state_names`` order."""
        return self._state[1]

    @property
    def input_slots(self):
        """Per file (v, i): the slots a step reads the inputs from, in ``input_names`` order."""
        return self._inputs[1]

    @property
    def leaf_state_slots(self):
        """Per file (v, i): (paths, state) the slot each path leaves each state value in."""
        return self._leaf_state

    # ---- running ------------------------------------------------------------------------------
    @property
    def v_dtype(self):
        """dtype of the value file: int64 (c3x images), float64, float32 (ieee32)."""
        return (np.int64, np.float64, np.float32)[self.fmt]

    def _bits(self, a: np.ndarray) -> np.ndarray:
        return a if self.fmt == 0 else np.ascontiguousarray(a, np.float64).view(np.int64)

    def run(self, inputs: dict, state: dict | None = None, *, engine: str = "auto") -> RunResult:
        """Run over ``inputs`` {name: (K, *batch) words/flags}; ``state`` {name: words} or the
        spec's initial words.  ``engine``: 'codegen' (straight-line code generated from the
        tape, dsp.trace.codegen), 'interp' (the tape interpreter) or 'auto': codegen when its
        machine code is cached or the run has ``AUTO_CODEGEN_SAMPLES`` samples or more (its
        first compile costs tens of seconds), else interp.  Returns outputs (K, *batch), the
        final state and the counts."""
        _jit()
        first = np.asarray(inputs[next(iter(self.input_spec))])
        k_len, batch = first.shape[0], first.shape[1:]
        b = int(np.prod(batch, dtype=np.int64))
        state = {n: state[n] if state and n in state else init
                 for n, (_, init) in self.state_spec.items()}
        dt = (self.v_dtype, np.int64)
        files = [np.stack([np.broadcast_to(np.asarray(state[n]).astype(d), batch).reshape(b)
                           for n in names], 1) if names else np.zeros((b, 0), d)
                 for names, d in zip(self._state[2], dt)]
        ins = []
        for names, d in zip(self._inputs[2], dt):
            arrs = [np.asarray(inputs[n]) for n in names]
            if any(a.shape != first.shape for a in arrs):
                raise ValueError(f"inputs {names}: shapes differ from {first.shape}")
            ins.append(np.ascontiguousarray(np.stack([a.astype(d).reshape(k_len, b).T
                                                      for a in arrs], 2))
                       if names else np.zeros((b, k_len, 0), d))
        (ov_names, ov_slots), (oi_names, oi_slots) = self._leaf_out
        out_v = np.zeros((b, k_len, len(ov_names)), self.v_dtype)
        out_i = np.zeros((b, k_len, len(oi_names)), np.int64)
        runs = np.zeros((b, len(self.paths)), np.int64)
        leaf = np.zeros((b, k_len), np.int64)
        events = np.zeros((b, 2), np.int64)
        if engine == "auto":
            from dsp.trace.codegen import is_cached
            engine = "codegen" if k_len * b >= AUTO_CODEGEN_SAMPLES or is_cached(self) \
                else "interp"
        if engine == "codegen":
            from dsp.trace.codegen import generated
            _by_streams(generated(self), (files[0], files[1], ins[0], ins[1], out_v, out_i,
                                          runs, leaf, events), range(9), self.fmt == 0)
        elif engine == "interp":
            st_v, bits_out = self._bits(files[0]), self._bits(out_v)
            _by_streams(_run, (self.fmt, self.tape, self.v0, self.i0, self._state[1][0],
                               self._state[1][1], st_v, files[1], self._inputs[1][0],
                               self._inputs[1][1], self._bits(ins[0]), ins[1],
                               self._leaf_state[0], self._leaf_state[1], ov_slots, oi_slots,
                               bits_out, out_i, runs, leaf, events),
                        (6, 7, 10, 11, 16, 17, 18, 19, 20), self.fmt == 0)
            files[0], out_v = (x if self.fmt == 0 else x.view(np.float64).astype(self.v_dtype)
                               for x in (st_v, bits_out))
        else:
            raise ValueError(f"engine must be 'auto', 'codegen' or 'interp', got {engine!r}")
        outputs = {}
        for names, arr in ((ov_names, out_v), (oi_names, out_i)):
            for j, n in enumerate(names):
                col = arr[:, :, j].T             # a view: callers mostly read a few samples
                if self.output_kinds[n] == "bool":
                    col = col.astype(bool)
                outputs[n] = col.reshape((k_len,) + batch)
        final = {}
        for names, arr in zip(self._state[2], files):
            for j, n in enumerate(names):
                col = np.ascontiguousarray(arr[:, j])
                final[n] = col.reshape(batch) if batch else \
                    col[0].item() if col.dtype.kind == "i" else col[0]   # np.float32 stays
        return RunResult(outputs, final, self.path_counts, runs, events,
                         np.ascontiguousarray(leaf.T).reshape((k_len,) + batch))


_THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
_POOL: list = []            # the worker threads, made at the first batch that uses them


def _by_streams(fn, args: tuple, streams, threads: bool) -> None:
    """``fn(*args)``, a compiled run (nogil) whose arguments at the positions ``streams`` have
    the streams on their first axis: with ``threads``, several streams and cores, one call per
    thread on a contiguous share of the streams (views: each writes its own rows), so a batch
    uses every core; the streams are independent, so the results are the same bits as one
    call's.  Threads pay where the tape is compute-bound: c3x, whose primitives are emulated.
    The float64 and ieee32 tapes are bound by writing the per-sample lane outputs, which more
    threads do not speed up, and threads would fault a batch's fresh output pages in together
    (docs/performance.md), so they run in one."""
    b = len(args[next(iter(streams))])
    n = min(b, _THREADS or 1) if threads else 1
    if n < 2:
        fn(*args)
        return
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(_THREADS, thread_name_prefix="rotorfdi-tape"))
    cuts = np.linspace(0, b, n + 1).astype(int)
    at = set(streams)
    jobs = [_POOL[0].submit(fn, *(a[lo:hi] if j in at else a for j, a in enumerate(args)))
            for lo, hi in zip(cuts[:-1], cuts[1:])]
    for job in jobs:
        job.result()


def _split(spec: dict, slots: dict, glob) -> tuple:
    """(kinds, (v slots, i slots), (v names, i names)) of a state or input spec."""
    names = ([n for n, k in spec.items() if _kind(k) in ("word", "reg")],
             [n for n, k in spec.items() if _kind(k) not in ("word", "reg")])
    return (spec, tuple(np.array([glob[f](slots[n]) for n in ns], np.int64)
                        for f, ns in zip("vi", names)), names)


def _kind(k):
    return k[0] if isinstance(k, tuple) else k


def compile_step(step, fmt, state_spec: dict, input_spec: dict) -> CompiledKernel:
    """Trace ``step(ar, state, inputs) -> (state, outputs)`` for ``fmt`` (name or Arith).

    ``state_spec``: {name: (kind, initial word)}, ``input_spec``: {name: kind}; kinds are
    'word' (memory word), 'reg' (register value), 'int', 'bool'.
    """
    target = make_arith(fmt) if isinstance(fmt, str) else fmt
    return CompiledKernel(step, target, state_spec, input_spec)


# ---------------------------------------------------------------------------------------------
# the interpreter

(_LOAD, _STORE, _ADD, _SUB, _MUL, _NEG, _ABS, _RND, _LT, _ISZERO, _WHERE, _FIX, _FLOAT, _SPLIT,
 _SCALE2, _RECIP, _RSQRT, _SQRT, _EXP, _SIN, _COS, _LOG, _ASINH, _IAND, _ISUB, _INEG, _ASH, _BAND,
 _BOR, _BNOT, _IADD, _GUARD, _END) = range(33)
assert list(OPS)[_RND] == "RND" and list(OPS)[_END] == "END" and len(OPS) == 33
assert list(OPS)[_ADD:_MUL + 1] == ["ADD", "SUB", "MUL"]


def _jit() -> None:
    """Compile the interpreter and the rules (dsp.trace.semantics) once per process."""
    global c3x
    from dsp.formats import c3x
    sem.jit()


@sem.compiled_later(cache=True, nogil=True, error_model="numpy")
def _run(fmt, tape, v0, i0, sv, si, st_v, st_i, inv, ini, in_v, in_i, lsv, lsi, lov, loi,
         out_v, out_i, runs, leaf, events):
    """Streams x samples x tape.  fmt: 0 c3x, 1 float64, 2 ieee32 (values as float64 bits)."""
    tv, ti = np.empty(sv.size, np.int64), np.empty(si.size, np.int64)
    for b in range(in_v.shape[0]):
        v, iv, ev = v0.copy(), i0.copy(), events[b]
        vf = v.view(np.float64)
        for j in range(sv.size):
            v[sv[j]] = st_v[b, j]
        for j in range(si.size):
            iv[si[j]] = st_i[b, j]
        for k in range(in_v.shape[1]):
            for j in range(inv.size):
                v[inv[j]] = in_v[b, k, j]
            for j in range(ini.size):
                iv[ini[j]] = in_i[b, k, j]
            pc = 0
            while True:
                op, o, x, y, z = tape[pc, 0], tape[pc, 1], tape[pc, 2], tape[pc, 3], tape[pc, 4]
                pc += 1
                if _ADD <= op <= _MUL:                   # ADD, SUB, MUL
                    if fmt == 0:
                        v[o] = sem.flagged(sem.c3x_arith(op - _ADD, v[x], v[y]), ev)
                    else:
                        vf[o] = sem.ieee_arith(op - _ADD, vf[x], vf[y], fmt == 2, ev)
                elif op == _LOAD:
                    v[o] = c3x.ldf_st(v[x])[0] if fmt == 0 else v[x]
                elif op == _STORE:
                    v[o] = c3x.stf_k(v[x]) if fmt == 0 else v[x]
                elif op == _WHERE:
                    v[o] = sem.sel(iv[x], v[y], v[z])
                elif op == _NEG or op == _ABS:
                    if fmt == 0:
                        v[o] = sem.flagged(c3x.negf_st(v[x]) if op == _NEG else c3x.absf_st(v[x]),
                                        ev)
                    else:
                        vf[o] = -vf[x] if op == _NEG else abs(vf[x])
                elif op == _RND:                         # c3x only (identity elsewhere)
                    v[o] = sem.flagged(c3x.rnd_st(v[x]), ev)
                elif op == _LT:
                    if fmt == 0:
                        iv[o] = 1 if c3x.cmpf_st(v[x], v[y]) & c3x.ST_N else 0
                    else:
                        iv[o] = 1 if vf[x] < vf[y] else 0
                elif op == _ISZERO:
                    if fmt == 0:
                        iv[o] = 1 if ((v[x] >> 32) & 0xFF) == 0x80 else 0
                    else:
                        iv[o] = 1 if vf[x] == 0.0 else 0
                elif op == _FIX:
                    if fmt == 0:
                        iv[o] = sem.flagged(c3x.fix_st(v[x]), ev)
                    else:
                        iv[o] = sem.ieee_fix(vf[x], ev)
                elif op == _FLOAT:
                    if fmt == 0:
                        v[o] = c3x.float_st(iv[x])[0]
                    elif fmt == 1:
                        vf[o] = float(iv[x])
                    else:
                        vf[o] = np.float32(iv[x])
                elif op == _SPLIT:
                    if fmt == 0:
                        v[o], iv[tape[pc - 1, 5]] = sem.split_c3x(v[x])
                    else:
                        vf[o], iv[tape[pc - 1, 5]] = sem.ieee_split(vf[x])
                elif op == _SCALE2:
                    n = iv[y]
                    if fmt == 0:
                        v[o] = sem.scale2_c3x(v[x], n, ev)
                    elif fmt == 1:
                        vf[o] = sem.f64_scale2(vf[x], n, ev)
                    else:
                        vf[o] = sem.f32_scale2(vf[x], n, ev)
                elif op == _RECIP:
                    vf[o] = sem.f64_recip(vf[x], ev)
                elif op == _RSQRT:
                    vf[o] = sem.f64_rsqrt(vf[x], ev)
                elif op == _SQRT:
                    vf[o] = sem.f64_sqrt(vf[x], ev)
                elif op == _SIN:
                    vf[o] = sem.f64_sin(vf[x], ev)
                elif op == _COS:
                    vf[o] = sem.f64_cos(vf[x], ev)
                elif op == _IAND:
                    iv[o] = iv[x] & y
                elif op == _ISUB:
                    iv[o] = iv[x] - iv[y]
                elif op == _INEG:
                    iv[o] = -iv[x]
                elif op == _ASH:
                    iv[o] = iv[x] << y if y >= 0 else iv[x] >> -y
                elif op == _BAND:
                    iv[o] = 1 if iv[x] != 0 and iv[y] != 0 else 0
                elif op == _BOR:
                    iv[o] = 1 if iv[x] != 0 or iv[y] != 0 else 0
                elif op == _BNOT:
                    iv[o] = 1 if iv[x] == 0 else 0
                elif op == _IADD:
                    iv[o] = iv[x] + iv[y]
                elif op == _GUARD:
                    if iv[x] != 0:
                        pc = y
                else:                                    # END of path x
                    for j in range(lov.shape[1]):
                        out_v[b, k, j] = v[lov[x, j]]
                    for j in range(loi.shape[1]):
                        out_i[b, k, j] = iv[loi[x, j]]
                    for j in range(sv.size):
                        tv[j] = v[lsv[x, j]]
                    for j in range(si.size):
                        ti[j] = iv[lsi[x, j]]
                    for j in range(sv.size):
                        v[sv[j]] = tv[j]
                    for j in range(si.size):
                        iv[si[j]] = ti[j]
                    runs[b, x] += 1
                    leaf[b, k] = x
                    break
        for j in range(sv.size):
            st_v[b, j] = v[sv[j]]
        for j in range(si.size):
            st_i[b, j] = iv[si[j]]
