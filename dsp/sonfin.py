"""SONFIN recall, written once over ``dsp.formats.base``.

Juang & Lin, IEEE TFS 6(1), 1998; Bai et al. 2000, eq. (44).

The six layers of docs/sonfin.md §1 as the firmware evaluates them, for the network of
``dsp.sonfin_tables.SonfinNetwork`` quantized to target words by :func:`quantize_network`:

    x_s   = (x - offset) * scale                 optional input scaling (scale precomputed),
            or asinh((x - offset) * scale)       with ``asinh`` (dsp.formats.elementary.asinh)
    u     = R x_s                                layer 1 (optional linear transformation)
    q_k   = ((u_j(k) - c_k) * iw_k)**2           layer 2, iw_k = 1/w_k precomputed on the host
    s_i   = sum_j q_{k(i, j)}                    layer 3: F_i = exp(-s_i)
    F'_i  = exp(-min(s_i - s_min, S_CAP))        s_min = min_i s_i, so the nearest rule fires 1
    y_o   = (sum_i F'_i f_oi) * recip(sum_i F'_i)       layers 4-6,
            f_oi = a0 + sum_{j in T_oi} a_j x_s,j
    class = argmax_o y_o                         (the first of equal maxima)

Choices (documented in docs/sonfin.md):
  * **one exp per rule** (exp of the summed squared distances), not one per membership function
    and a product: the C3x has no exp instruction (dsp.formats.elementary.exp, 45 ops); the trained
    networks have R/M = 0.78-1.09 rules per fuzzy set, so neither form is clearly cheaper
    (+-10 %); the per-rule sum has one rounding where the product has n, and it allows the
    min shift below, which decided it;
  * the **min shift** leaves phi_i = F_i / sum F unchanged mathematically but makes the nearest
    rule fire 1 (exp(0), to the routine's accuracy), so the normalization never divides by an
    underflowed sum;
    ``nearest = s_min = -ln max_i F_i`` is returned for a reject test (one CMPF);
  * the **cap** S_CAP = 60 keeps exp inside its tested domain [-60, 60] (docs/arithmetic.md) and
    out of the flush-to-zero path, so ``ar.events`` stays a health record (e**-60 = 9e-27);
  * normalization multiplies each output by 1/sum once (O multiplies) instead of forming
    phi_i (R multiplies);
  * absent consequent terms are not in the tables and cost nothing.

Register / memory schedule (C3x: eight 40-bit registers; every table read is an LDF)
    tables in memory: offset, scale (n), R (n*n), c, iw (M), a0 (O*R), present terms only.
    scratch words (spills, STF truncates on c3x): x_s (n), u (n), q (M), s (R), F' (R).
    layer 2 loops over inputs: u_j, difference, product live (3 registers).
    layer 3: accumulator, running min, temporary (3).  exp: s_min and the sum stay live (2)
    besides the routine's own.  layers 5-6: 1/sum, output accumulator, f, product (4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.sonfin_tables import SonfinNetwork

__all__ = ["S_CAP", "SonfinWords", "SonfinOutput", "quantize_network", "sonfin_recall",
           "class_index", "recall_batch"]

S_CAP = 60.0


@dataclass(frozen=True)
class SonfinWords:
    """A network as the firmware holds it.

    Target words plus integer index tables.
    """

    format: str
    labels: tuple[str, ...]
    mf_input: np.ndarray                 # (M,) int
    centre: list                         # M words c_k
    inv_width: list                      # M words 1/w_k
    rule_mf: np.ndarray                  # (R, n) int
    a0: list                             # a0[o][i] word
    terms: tuple                         # terms[o][i] = ((j, word a_oij), ...) present terms only
    lt: list | None = None               # lt[j][l] words, or None
    offset: list | None = None           # n words, or None (inputs already scaled)
    scale: list | None = None            # n words
    asinh: bool = False                  # x_s = asinh((x - offset) * scale)

    @property
    def n_inputs(self) -> int:
        """Number of inputs n."""
        return int(self.rule_mf.shape[1])

    @property
    def n_terms(self) -> int:
        """Number of present consequent terms, all outputs (excluding a0)."""
        return sum(len(t) for row in self.terms for t in row)

    @property
    def table_reads(self) -> int:
        """The table words one :func:`sonfin_recall` loads, each once: offset and scale (n
        each, with the scaling), the linear transform (n^2), centres and inverse widths (M
        each), a0 (O R) and the present terms.  Its other loads are its own stored words."""
        n, m = self.n_inputs, len(self.centre)
        return (2 * n * (self.offset is not None) + (n * n if self.lt is not None else 0)
                + 2 * m + sum(map(len, self.a0)) + self.n_terms)


@dataclass(frozen=True)
class SonfinOutput:
    """One recall's outputs.

    Output words, relative firing words, s_min and the decision.
    """

    scores: list          # O words y_o
    firing: list          # R words F'_i = F_i / max_r F_r
    nearest: object       # register s_min = -ln max_i F_i
    decision: object      # int (or int array over the batch): index of the largest score


def quantize_network(ar, net: SonfinNetwork, *, offset=None, scale=None,
                     asinh: bool = False) -> SonfinWords:
    """The words the firmware holds for ``net`` in format ``ar``.

    Parameters
    ----------
    ar : Arith
        Target number format (its ``encode`` rounds the host's float64 values).
    net : SonfinNetwork
        The trained network (float64).
    offset, scale : array_like (n,), optional
        Input scaling applied on target as (x - offset) * scale; both or neither.
    asinh : bool
        The scaled input is asinh((x - offset) * scale) (needs offset and scale).

    Returns
    -------
    SonfinWords
        1/w_k is computed in float64 on the host and then encoded, so no divide runs on target.
    """
    if (offset is None) != (scale is None):
        raise ValueError("offset and scale go together: give both or neither")
    if asinh and offset is None:
        raise ValueError("asinh scaling needs an offset and a scale")
    n = net.n_inputs

    def words(values):
        return [ar.encode(float(v)) for v in np.ravel(values)]

    terms = tuple(tuple(tuple((int(j), ar.encode(float(net.consequent[o, i, 1 + j])))
                              for j in np.flatnonzero(net.term_mask[o, i]))
                        for i in range(net.n_rules)) for o in range(net.n_outputs))
    if offset is not None:
        offset, scale = (np.asarray(v, dtype=np.float64) for v in (offset, scale))
        if offset.shape != (n,) or scale.shape != (n,):
            raise ValueError(f"offset and scale must have shape ({n},)")
        offset, scale = words(offset), words(scale)
    return SonfinWords(
        format=ar.name, labels=tuple(net.labels), mf_input=np.array(net.mf_input),
        centre=words(net.mf_centre), inv_width=words(1.0 / np.asarray(net.mf_width, dtype=float)),
        rule_mf=np.array(net.rule_mf), a0=[words(net.consequent[o, :, 0])
                                           for o in range(net.n_outputs)],
        terms=terms, lt=None if net.lt is None else [words(row) for row in net.lt],
        offset=offset, scale=scale, asinh=bool(asinh))


def sonfin_recall(ar, tables: SonfinWords, x: list) -> SonfinOutput:
    """Recall one pattern (or a batch of streams).

    Parameters
    ----------
    ar : Arith
        The number format the tables were quantized to.
    tables : SonfinWords
        From :func:`quantize_network` with the same format.
    x : list of n words
        The feature words (raw features if the tables carry scaling, else scaled inputs).

    Returns
    -------
    SonfinOutput
    """
    if tables.format != ar.name:
        raise ValueError(f"tables are {tables.format} words, the arithmetic is {ar.name}")
    if len(x) != tables.n_inputs:
        raise ValueError(f"x must be {tables.n_inputs} words, got {len(x)}")
    xs = _scaled(ar, tables, x)
    u = xs if tables.lt is None else _transform(ar, tables.lt, xs)
    q = _memberships(ar, tables, u)
    s, smin = _rule_distances(ar, tables.rule_mf, q)
    firing, total = _firing(ar, s, smin)
    r = ar.recip(total)
    scores = [ar.store(ar.mul(_weighted_sum(ar, tables, o, firing, xs), r))
              for o in range(len(tables.labels))]
    return SonfinOutput(scores, firing, smin, class_index(ar, scores))


def recall_batch(ar, tables: SonfinWords, X) -> tuple[np.ndarray, np.ndarray]:
    """Recall the rows of X (B, n) as streams (host side).

    Encodes X, runs :func:`sonfin_recall`, decodes.

    Returns scores (B, O) and relative firing (B, R) as float64.
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != tables.n_inputs:
        raise ValueError(f"X must be (B, {tables.n_inputs}), got {X.shape}")
    out = sonfin_recall(ar, tables, [ar.encode(X[:, j]) for j in range(X.shape[1])])
    def decoded(words):
        return np.stack([np.asarray(ar.decode(w), dtype=np.float64) for w in words], axis=1)

    return decoded(out.scores), decoded(out.firing)


def _scaled(ar, tables, x):
    """x_s = (x - offset) * scale, or asinh of it with ``tables.asinh``, stored (n words).

    The identity when the tables carry no scaling.
    """
    if tables.offset is None:
        return list(x)
    z = [ar.mul(ar.sub(ar.load(xj), ar.load(o)), ar.load(sc))
         for xj, o, sc in zip(x, tables.offset, tables.scale)]
    return [ar.store(ar.asinh(v) if tables.asinh else v) for v in z]


def _transform(ar, lt, xs):
    """u_j = sum_l R_jl x_s,l, stored (n words)."""
    u = []
    for row in lt:
        acc = ar.mul(ar.load(row[0]), ar.load(xs[0]))
        for w, xl in zip(row[1:], xs[1:]):
            acc = ar.mac(acc, ar.load(w), ar.load(xl))
        u.append(ar.store(acc))
    return u


def _memberships(ar, tables, u):
    """q_k = ((u_j(k) - c_k) iw_k)**2, stored (M words).

    Loops input by input, so u_j is loaded once.
    """
    q = [None] * len(tables.centre)
    for j, uj in enumerate(u):
        reg = ar.load(uj)
        for k in np.flatnonzero(tables.mf_input == j):
            d = ar.mul(ar.sub(reg, ar.load(tables.centre[k])), ar.load(tables.inv_width[k]))
            q[k] = ar.store(ar.mul(d, d))
    return q


def _rule_distances(ar, rule_mf, q):
    """s_i = sum_j q_{k(i,j)} (stored) and s_min (register)."""
    s, smin = [], None
    for ks in rule_mf:
        acc = ar.load(q[ks[0]])
        for k in ks[1:]:
            acc = ar.add(acc, ar.load(q[k]))
        smin = acc if smin is None else ar.where(ar.lt(acc, smin), acc, smin)
        s.append(ar.store(acc))
    return s, smin


def _firing(ar, s, smin):
    """F'_i = exp(-min(s_i - s_min, S_CAP)) and their sum.

    F'_i stored, the sum in a register.
    """
    cap = ar.const(S_CAP)
    firing, total = [], None
    for si in s:
        d = ar.sub(ar.load(si), smin)
        d = ar.where(ar.gt(d, cap), cap, d)
        f = ar.exp(ar.neg(d))
        total = f if total is None else ar.add(total, f)
        firing.append(ar.store(f))
    return firing, total


def _weighted_sum(ar, tables, o, firing, xs):
    """sum_i F'_i f_oi with f_oi = a0 + sum of the present terms only."""
    acc = None
    for i, fw in enumerate(firing):
        f = ar.load(tables.a0[o][i])
        for j, w in tables.terms[o][i]:
            f = ar.mac(f, ar.load(w), ar.load(xs[j]))
        p = ar.mul(ar.load(fw), f)
        acc = p if acc is None else ar.add(acc, p)
    return acc


def class_index(ar, scores):
    """Index of the first largest score (by the chip's compares: the recall's decision).

    CMPF, LDFcond, LDIcond per output after the first.
    """
    best, idx = ar.load(scores[0]), 0
    for o, w in enumerate(scores[1:], start=1):
        v = ar.load(w)
        up = ar.gt(v, best)
        best = ar.where(up, v, best)
        ar.count("LDIcond")
        idx = np.where(up, o, idx) if np.ndim(up) else (o if up else idx)
    return idx
