"""Tracing a kernel step into a tape: the kernel's own source, run once on symbols.

A dsp kernel has data-independent control flow (every branch on data is ``ar.where``), so one
call of its step is a fixed sequence of primitives.  :class:`TracingArith` implements the Arith
interface on *symbols* -- handles of slots -- and records each primitive as it is called: opcode,
input slots, output slots.  A kernel that branches in Python on a traced value is caught
(:class:`TraceError` from ``__bool__``); one that computes on a value with numpy instead of
``ar`` is caught too (unsupported ufuncs and array functions raise).

Slots live in two files: ``v`` (register values and memory words of the target format) and
``i`` (FIX integers, exponents, conditions).  Constants -- ``ar.const`` and loads of concrete
words such as coefficient tables -- are folded into a constant pool *encoded by the target
format itself* (its own ``const`` / ``load``), still charged per call.  State words and inputs
are bound to slots; the step's returned state and outputs name the slots to read back.

Counts: each opcode charges the mnemonics the target's own method charges, measured once by
calling that method (so the mix is the target's by construction); a path's counts are the sum
over its primitives, including folded constants and direct ``ar.count`` calls.

Sections: ``ar.section(name)`` starts kernel ``name``'s part of a fused program (several
kernels in one step): each path keeps its counts per section too, so every kernel is priced
apart.  ``ar.restart(first, word, fresh)`` is a select charged nothing (an accumulator's restart
that the firmware charges elsewhere).

Rare-path guards: ``if np.any(cond):`` around a routine that only some streams need (the RLS
resets) is the one data-dependent branch the kernels take; under tracing ``np.any`` records a
GUARD and the step is re-traced for each outcome, so the program is a small tree of paths, each
ending in its own END (its own counts, state and output slots).  See docs/fast_path.md.
"""

from __future__ import annotations

import copy
from collections import Counter
from types import FunctionType

import numpy as np

from dsp.formats.base import Arith

__all__ = ["TraceError", "Sym", "TracingArith", "Path", "trace_paths", "OPS", "SIGNATURES",
           "ELEMENTARY"]

# opcode: (result kinds, operand kinds); kinds: v = value/word, i = integer/condition
SIGNATURES = {
    "LOAD": ("v", "v"), "STORE": ("v", "v"), "ADD": ("v", "vv"), "SUB": ("v", "vv"),
    "MUL": ("v", "vv"), "NEG": ("v", "v"), "ABS": ("v", "v"), "RND": ("v", "v"), "LT": ("i", "vv"),
    "ISZERO": ("i", "v"), "WHERE": ("v", "ivv"), "FIX": ("i", "v"), "FLOAT": ("v", "i"),
    "SPLIT": ("vi", "v"), "SCALE2": ("v", "vi"),
    "RECIP": ("v", "v"), "RSQRT": ("v", "v"), "SQRT": ("v", "v"), "EXP": ("v", "v"),
    "SIN": ("v", "v"), "COS": ("v", "v"), "LOG": ("v", "v"), "ASINH": ("v", "v"),
    "IAND": ("i", "i"), "ISUB": ("i", "ii"), "INEG": ("i", "i"), "ASH": ("i", "i"),
    "BAND": ("i", "ii"), "BOR": ("i", "ii"), "BNOT": ("i", "i"), "IADD": ("i", "ii"),
    "GUARD": ("", "i"), "END": ("", ""),
}
OPS = {name: code for code, name in enumerate(SIGNATURES)}
ELEMENTARY = ("recip", "rsqrt", "sqrt", "exp", "sin", "cos", "log", "asinh")
_COMPOUND = ("mac", "gt", "div")


class TraceError(TypeError):
    """A kernel did what a fixed tape cannot hold (a Python branch on data, numpy on values)."""


class Sym:
    """A traced value: a slot of kind 'v' (register/word), 'int' or 'bool' (both in file i);
    ``word``: a memory word folded into the constant pool (a load of a concrete word: the
    SONFIN tables), not a literal constant of the code (``ar.const``)."""

    __slots__ = ("rec", "kind", "slot", "word")

    def __init__(self, rec, kind, slot, word=False):
        self.rec, self.kind, self.slot, self.word = rec, kind, slot, word

    @property
    def file(self) -> str:
        return "v" if self.kind == "v" else "i"

    def __bool__(self):
        raise TraceError("a kernel branched in Python on a traced value (data-dependent control "
                         "flow); select with ar.where instead")

    def __repr__(self) -> str:
        return f"<Sym {self.kind} {self.slot}>"

    # ---- the few host-side operations kernels apply to conditions and counters ----------
    def _bool_op(self, name, other):
        if self.file != "i":
            raise TraceError(f"operator on a traced value: use ar.* ({name})")
        return self.rec.emit(name, (self, other), "int" if name == "IADD" else "bool")

    def __and__(self, other):
        return self._bool_op("BAND", other)

    __rand__ = __and__

    def __or__(self, other):
        return self._bool_op("BOR", other)

    __ror__ = __or__

    def __add__(self, other):
        return self._bool_op("IADD", other)

    __radd__ = __add__

    def __array__(self, dtype=None, copy=None):
        """A dummy scalar of the target's word dtype: shape/dtype checks (check_words) pass."""
        return np.zeros((), dtype=dtype or self.rec.word_dtype)

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        names = {np.logical_not: "BNOT", np.logical_and: "BAND", np.bitwise_and: "BAND",
                 np.logical_or: "BOR", np.bitwise_or: "BOR", np.add: "IADD"}
        name = names.get(ufunc) if method == "__call__" and not kwargs else None
        syms = [x for x in inputs if isinstance(x, Sym)]
        if name is None or any(s.file != "i" for s in syms):
            raise TraceError(f"numpy {ufunc.__name__} on a traced value: compute with ar.*")
        if name == "BNOT":
            return self.rec.emit(name, inputs, "bool")
        a, b = inputs
        return (a if isinstance(a, Sym) else b)._bool_op(name, b if isinstance(a, Sym) else a)

    def __array_function__(self, func, types, args, kwargs):
        if func in (np.any, np.all) and len(args) == 1 and not kwargs:
            return self.rec.guard(args[0])
        if func is np.shape:
            return ()
        if func is np.ndim:
            return 0
        raise TraceError(f"numpy {func.__name__} on a traced value: compute with ar.*")


class _Pool:
    """Constants shared by every path of one program: (file, 64-bit pattern) -> pool index."""

    def __init__(self):
        self.index: dict = {}
        self.values = {"v": [], "i": []}

    def intern(self, file: str, bits: int) -> int:
        key = (file, bits)
        if key not in self.index:
            self.index[key] = len(self.values[file])
            self.values[file].append(bits)
        return self.index[key]


class Path:
    """One traced path: ops, guard outcomes, counts, and the slots of state and outputs.

    Slots are ints: ``>= 0`` local to the path (numbered in trace order, so paths that share a
    prefix share its slots), ``< 0`` the constant ``-1 - k`` of the shared pool.
    """

    def __init__(self, target: Arith, pool: _Pool, prefix: tuple):
        self.target, self.pool, self.prefix = target, pool, prefix
        self.word_dtype = np.asarray(target.encode(0.0)).dtype
        self.ops: list = []           # (name, outs, ins, imm)
        self.counts: Counter = Counter()
        self.outcomes: list = []      # guard outcomes in trace order
        self.guard_at: list = []      # op index of each guard
        self._decided: dict = {}
        self.n = {"v": 0, "i": 0}
        self.state_out: dict = {}
        self.outputs: dict = {}
        self.marks: list = []         # (section name, counts when it began)
        self.mark_ops: list = []      # the op index where each section began
        self.op_mix: dict = {}        # op index -> the mnemonics it charged
        self.word_reads: dict = {}    # op index -> its operands read from memory words (Sym.word)

    # ---- slots ----------------------------------------------------------------------------
    def new(self, kind: str) -> Sym:
        file = "v" if kind == "v" else "i"
        self.n[file] += 1
        return Sym(self, kind, self.n[file] - 1)

    def const(self, file: str, value, word: bool = False) -> Sym:
        if file == "v":
            bits = int(value) if self.word_dtype.kind == "i" else \
                int(np.float64(value).view(np.int64))
            return Sym(self, "v", -1 - self.pool.intern("v", bits), word)
        return Sym(self, "bool" if isinstance(value, (bool, np.bool_)) else "int",
                   -1 - self.pool.intern("i", int(value)))

    def operand(self, x, file: str) -> Sym:
        """x as a slot of ``file``: a symbol of that file, or a concrete value interned."""
        if isinstance(x, Sym):
            if x.rec is not self:
                raise TraceError("a symbol from another trace")
            if x.file != file:
                raise TraceError(f"expected a {'value' if file == 'v' else 'integer'} operand, "
                                 f"got {x!r}")
            return x
        if np.ndim(x):
            raise TraceError("an array operand in a traced step (trace one stream)")
        return self.const(file, x)

    # ---- recording --------------------------------------------------------------------------
    def emit(self, name: str, args, kind: str = "v", imm: int = 0, mix: Counter | None = None):
        outs_k, ins_k = SIGNATURES[name]
        ins = tuple(self.operand(a, f) for a, f in zip(args, ins_k))
        words = tuple(j for j, a in enumerate(ins) if a.word)
        if words:
            self.word_reads[len(self.ops)] = words
        outs = tuple(self.new("v" if f == "v" else kind if kind != "v" else "int")
                     for f in outs_k)
        self.ops.append((name, tuple(o.slot for o in outs), tuple(s.slot for s in ins), imm))
        if mix:
            self.op_mix[len(self.ops) - 1] = mix
            self.counts.update(mix)
        return outs[0] if len(outs) == 1 else outs

    def guard(self, cond) -> bool:
        """The outcome of ``np.any(cond)``: the prefix's, else False (recorded as a GUARD)."""
        cond = self.operand(cond, "i")
        if cond.slot in self._decided:
            return self._decided[cond.slot]
        g = len(self.outcomes)
        outcome = bool(self.prefix[g]) if g < len(self.prefix) else False
        self.guard_at.append(len(self.ops))
        self.ops.append(("GUARD", (), (cond.slot,), 0))
        self.outcomes.append(outcome)
        self._decided[cond.slot] = outcome
        return outcome

    def mark(self, name: str) -> None:
        """Counts from here on belong to section ``name`` (until the next mark)."""
        self.marks.append((name, Counter(self.counts)))
        self.mark_ops.append(len(self.ops))

    def section_ops(self) -> dict:
        """{section: [(op index start, end)]}: where each section's ops lie in ``ops``."""
        names = [""] + [n for n, _ in self.marks]
        bounds = [0] + self.mark_ops + [len(self.ops)]
        out: dict = {}
        for name, a, b in zip(names, bounds, bounds[1:]):
            out.setdefault(name, []).append((a, b))
        return out

    def sections(self) -> dict:
        """{section: its counts} (one section '' before the first mark)."""
        marks = [("", Counter())] + self.marks + [(None, self.counts)]
        out: dict = {}
        for (name, at), (_, until) in zip(marks, marks[1:]):
            out[name] = out.get(name, Counter()) + (until - at)
        return {n: c for n, c in out.items() if n or c}

    def bind(self, values: dict, kinds: dict) -> dict:
        """Slots of the step's returned state/outputs: {name: (file, slot, kind)}."""
        out = {}
        for name, x in values.items():
            file = "v" if kinds.get(name, getattr(x, "kind", "v")) in ("v", "word", "reg") \
                else "i"
            s = self.operand(x, file)
            out[name] = (file, s.slot, s.kind)
        return out


class TracingArith(Arith):
    """The Arith interface recording a tape for ``target`` (whose ``name`` it carries)."""

    def __init__(self, path: Path):
        super().__init__()
        self._path, self._target = path, path.target
        self.name, self.huge = self._target.name, self._target.huge
        cls = type(self._target)
        for m in _COMPOUND:
            if getattr(cls, m) is not getattr(Arith, m):
                raise TraceError(f"{cls.__name__} overrides {m}: give it an opcode first")
        self._native = {m for m in ELEMENTARY if getattr(cls, m) is not getattr(Arith, m)}
        own = set(vars(TracingArith))
        for klass in cls.__mro__[:cls.__mro__.index(Arith)]:
            for m, f in vars(klass).items():
                if isinstance(f, FunctionType) and not m.startswith("_") and m not in own:
                    raise TraceError(f"{klass.__name__}.{m} has no opcode: "
                                     "teach dsp.trace.tracer it")
        self._scratch = copy.deepcopy(self._target)
        self._mixes: dict = {}

    def _mix(self, method: str, *args) -> Counter:
        """The counts the target's own ``method`` charges (measured once on sample operands)."""
        if method not in self._mixes:
            t = self._scratch
            t.reset_counts()
            getattr(t, method)(*args)
            self._mixes[method] = Counter(t.counts)
        return self._mixes[method]

    def _one(self):
        return self._scratch.const(1.5)

    def _op(self, name, method, args, kind="v", imm=0, probe=None):
        mix = self._mix(method, *(probe if probe is not None else [self._one()] * len(args)))
        return self._path.emit(name, args, kind, imm, mix)

    # ---- bookkeeping and host side --------------------------------------------------------
    def count(self, mnemonic: str, n: int = 1) -> None:
        self._path.counts[mnemonic] += n

    def section(self, name: str) -> None:
        """The following primitives are kernel ``name``'s: each path's counts are also kept per
        section (CompiledKernel.section_counts), so a fused program is priced per kernel."""
        self._path.mark(name)

    def restart(self, first, word, fresh):
        """``fresh`` where ``first`` else ``word``, charged nothing: a traced program's restart
        of an accumulator whose clearing the firmware charges elsewhere (the window's, at its
        end)."""
        return self._path.emit("WHERE", (first, fresh, word))

    def encode(self, x):
        return self._target.encode(x)

    def decode(self, word):
        if isinstance(word, Sym):
            raise TraceError("decode of a traced word inside a step (observation is host side)")
        return self._target.decode(word)

    def to_float(self, v):
        return self.decode(v)

    # ---- memory: constants and concrete words fold into the pool ---------------------------
    def const(self, x):
        self._path.counts.update(self._mix("const", 1.5))
        return self._path.const("v", self._scratch.const(x))

    def load(self, word):
        if isinstance(word, Sym):
            return self._op("LOAD", "load", (word,), probe=[self._scratch.encode(1.5)])
        self._path.counts.update(self._mix("load", self._scratch.encode(1.5)))
        return self._path.const("v", self._scratch.load(word), word=True)

    def store(self, v):
        return self._op("STORE", "store", (v,))

    # ---- arithmetic --------------------------------------------------------------------------
    def add(self, a, b):
        return self._op("ADD", "add", (a, b))

    def sub(self, a, b):
        return self._op("SUB", "sub", (a, b))

    def mul(self, a, b):
        return self._op("MUL", "mul", (a, b))

    def neg(self, a):
        return self._op("NEG", "neg", (a,))

    def abs(self, a):
        return self._op("ABS", "abs", (a,))

    def rnd(self, a):
        if type(self._target).rnd is Arith.rnd:
            return Arith.rnd(self, a)                # the target's identity, as it is
        return self._op("RND", "rnd", (a,))

    def lt(self, a, b):
        return self._op("LT", "lt", (a, b), "bool")

    def is_zero(self, a):
        return self._op("ISZERO", "is_zero", (a,), "bool")

    def where(self, cond, a, b):
        one = self._one()
        return self._op("WHERE", "where", (cond, a, b), probe=[True, one, one])

    def fix(self, a):
        return self._op("FIX", "fix", (a,), "int")

    def float_(self, i):
        return self._op("FLOAT", "float_", (i,), probe=[3])

    def split_exp(self, a):
        return self._op("SPLIT", "split_exp", (a,))

    def scale2(self, a, n):
        return self._op("SCALE2", "scale2", (a, n), probe=[self._one(), 3])

    # ---- integer ALU ---------------------------------------------------------------------------
    def iand(self, i, mask: int):
        return self._op("IAND", "iand", (i,), "int", int(mask), probe=[3, int(mask)])

    def isub(self, i, j):
        return self._op("ISUB", "isub", (i, j), "int", probe=[3, 1])

    def ineg(self, i):
        return self._op("INEG", "ineg", (i,), "int", probe=[3])

    def ash(self, i, n: int):
        return self._op("ASH", "ash", (i,), "int", int(n), probe=[3, int(n)])

    # ---- elementary routines: the target's own (a native opcode, or traced through) -------
    def _elementary(self, method, a):
        if method in self._native:
            return self._op(method.upper(), method, (a,))
        return getattr(Arith, method)(self, a)

    def recip(self, a):
        return self._elementary("recip", a)

    def rsqrt(self, a):
        return self._elementary("rsqrt", a)

    def sqrt(self, a):
        return self._elementary("sqrt", a)

    def exp(self, a):
        return self._elementary("exp", a)

    def sin(self, a):
        return self._elementary("sin", a)

    def cos(self, a):
        return self._elementary("cos", a)

    def log(self, a):
        return self._elementary("log", a)

    def asinh(self, a):
        return self._elementary("asinh", a)


def _trace(step, target, pool, prefix, state_spec, input_spec) -> Path:
    path = Path(target, pool, tuple(prefix))
    ar = TracingArith(path)
    state = {n: path.new("v" if k in ("word", "reg") else k) for n, (k, _) in state_spec.items()}
    inputs = {n: path.new("v" if k in ("word", "reg") else k) for n, k in input_spec.items()}
    path.state_in = {n: s.slot for n, s in state.items()}
    path.inputs = {n: s.slot for n, s in inputs.items()}
    new_state, outputs = step(ar, dict(state), inputs)
    if set(new_state) != set(state_spec):
        raise TraceError(f"step returned state {sorted(new_state)}, expected {sorted(state_spec)}")
    path.state_out = path.bind(new_state, {n: k for n, (k, _) in state_spec.items()})
    path.outputs = path.bind(outputs, {})
    return path


def trace_paths(step, target: Arith, state_spec: dict, input_spec: dict) -> list:
    """Every path of ``step`` over its guard outcomes: [(path, start op, parent guard op)].

    The first path takes no rare branch; each guard of a path spawns the path that takes it,
    which shares the ops before the guard.  ``step(ar, state, inputs) -> (state, outputs)``.
    """
    pool = _Pool()
    root = _trace(step, target, pool, (), state_spec, input_spec)
    out, todo = [], [(root, 0, None)]
    while todo:
        path, start, parent = todo.pop(0)
        out.append((path, start, parent))
        for g in range(len(path.prefix), len(path.outcomes)):
            sub = _trace(step, target, pool, tuple(path.outcomes[:g]) + (True,), state_spec,
                         input_spec)
            at = path.guard_at[g]
            if sub.ops[:at] != path.ops[:at]:
                raise TraceError("the step is not deterministic: paths differ before a guard")
            todo.append((sub, at + 1, (path, at)))
    root.pool = pool
    return out
