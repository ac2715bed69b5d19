"""Recursive least squares with forgetting factor (paper eqs. 6-11), once over ``dsp.formats.base``.

Two forms (``RlsState.form``, the tables' ``rls_form``), equal in exact arithmetic:
'conventional' updates P itself (eqs. 8-11 as printed, below); 'ud' updates Bierman's factors
P = U D U^T (after the conventional schedule).  The UD form keeps D >= 0 -- so P positive
semi-definite -- by construction in any number format, where the conventional form loses
positive definiteness in single precision when the regressors are near-collinear and lam < 1
lets P wind up (the DT model at constant speed: docs/bit_accuracy.md).

Per sample (eqs. 8-11), with h = P(k-1) psi(k):

    eps   = y(k) - psi^T theta(k-1)                        (8)
    den   = lam + psi^T h                                  (10, denominator)
    g     = h / den       (division as h * recip(den): the C3x has no divide)
    theta = theta + g eps                                  (9)
    P     = (P - g h^T) / lam                              (11)

P is kept exactly symmetric by storing only its upper triangle (row-major, d(d+1)/2 words) and
computing each entry once; ``g h^T`` is the symmetric form of ``F psi^T P`` since h = P psi.

Safeguards, counted and never silent (``RlsState.resets``, ``RlsState.bad_denominators``,
``RlsState.diverged``):
  * den <= 0 (P has lost positive definiteness numerically): theta is kept, P is reset to p0 I;
  * trace(P) > ``trace_max`` after the update (covariance wind-up, e.g. lam < 1 at constant
    speed): P is reset to p0 I.
The check is one CMPF per call; the reset routine runs (and is counted) only when some stream
needs it, like the branch the firmware takes.

Register / memory schedule of :func:`rls_step` (C3x; d = len(psi))
    memory: theta (d words), P (d(d+1)/2 words), h (d scratch words: a spill);
    phase 1 (d+2 registers): psi in R0..R(d-1), accumulator, product.  eps is computed first
      and stored at once (it is the kernel's output word anyway), then each h_i, then den in
      the accumulator; psi is dead after den.  d <= 6 fits the 8 registers.
    h spill: h_i is STF'ed as soon as it is complete and reloaded as a memory operand (d STF,
      d(d+5)/2 LDF of h per call); on c3x the STF truncates h to a single -- that is the
      firmware's arithmetic.
    recip(den) (dsp.formats.elementary.recip) uses its own 4 registers while nothing else is live;
      eps is reloaded once (LDF) for phase 3.
    phase 3 (6 registers): r = 1/den, eps, 1/lam, g_i, product, trace accumulator.
    With lam = 1 the 1/lam multiplies are not executed; without ``trace_max`` neither is the
    trace (d-1 ADDF).
    theta and P are rounded (``ar.rnd``: the C3x RND instruction) before each store: a
    truncating STF biases every entry of the recursion the same way and P drifts out of
    positive definiteness; rounding to nearest removes the bias for one cycle per word
    (c3x-vs-float64 CT feature error 0.012 -> 0.005 relative on the rotor kit, docs/results.md).

UD form (Bierman 1977; Ljung & Soderstrom 1983, sec. 6.2), P = U D U^T, U unit upper
triangular, with forgetting; per sample, alpha_0 = lam:

    eps   = y(k) - psi^T theta(k-1)                        (8)
    f     = U^T psi,  g_j = D_j f_j
    for j = 0 .. d-1:
        alpha_j+1 = alpha_j + f_j g_j                      (alpha_d = eq. 10's denominator)
        D_j      := D_j alpha_j / (alpha_j+1 lam)          (D_0 / alpha_1 for j = 0)
        mu_j      = -f_j / alpha_j
        for i < j:  U_ij := U_ij + k_i mu_j,   k_i := k_i + U_ij(old) g_j
        k_j       = g_j
    theta = theta + k eps / alpha_d                        (9; k / alpha_d = eq. 10's gain)

alpha_j >= lam > 0 whenever D >= 0 (each step adds D_j f_j^2 >= 0), and each new D_j is a
product and quotient of non-negatives: no denominator check, no bad-denominator reset.  The
costs are d reciprocals instead of one (alpha_j+1 for D_j and for the next mu).
    memory: theta (d), the packed slots of ``p`` (D_j at (j, j), U_ij at (i, j)), scratch
      f (d-1 words; f_0 = psi_0 is its word) and k (d words): spills, truncated by STF on c3x.
    phase 1 (d+2 registers): psi, accumulator, product: eps (stored), then f_j = psi_j +
      sum_i<j U_ij psi_i (stored); psi is dead after f.
    phase 2, column j: f_j, g_j (LDF D_j, MPYF), alpha_j and alpha_j+1, 1/alpha_j (the previous
      column's reciprocal), then recip(alpha_j+1) in its own 4 registers (8 live); D_j is
      reloaded for its update (LDF), then U_ij and k_i in 7 registers (alpha, r, r_prev, g_j,
      mu, U_ij, k_i / product).  U and D are rounded (RND) before their STF, the scratch k is not.
    phase 3: theta_i += (k_i r_d) eps, RND, STF.
    trace_max (optional): trace(U D U^T) = sum_j D_j (1 + sum_i<j U_ij^2) from the stored words
      after the update (d(d-1)/2 MAC, d MPYF, d-1 ADDF), then the same reset as above (P := p0 I
      is U = I, D = p0 I: the same words).
    d = 4, lam < 1: 83 MPYF, 26 ADDF, 20 SUBF, 80 LDF, 28 STF, 14 RND, 4 recip (c3x, recip
      included; conventional: 60 / 20 / 18 / 67 / 19 / 14, 1 recip).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dsp.svf import check_words

__all__ = ["RlsState", "FORMS", "rls_init", "rls_step", "rls_run", "rls_reference", "tri_index",
           "p_matrix", "ud_factors"]

FORMS = ("conventional", "ud")
"""RLS forms: eqs. 8-11 on P itself, or Bierman's UD factorisation of P."""


@dataclass
class RlsState:
    """theta (d words), the packed upper triangle ``p`` (d(d+1)/2 words) and the health counters.

    ``form`` 'conventional': ``p`` holds P itself; 'ud': ``p`` holds P's factors P = U D U^T in
    the same slots -- D_j on the diagonal slot (j, j), U_ij (i < j) off it, U's unit diagonal
    implicit -- so P(0) = p0 I and a reset to it are the same words in both forms.
    """

    theta: list
    p: list
    p0: float
    batch: tuple = ()
    resets: np.ndarray = field(default=None)
    bad_denominators: np.ndarray = field(default=None)
    form: str = "conventional"

    def __post_init__(self):
        if self.form not in FORMS:
            raise ValueError(f"form must be one of {FORMS}, got {self.form!r}")
        if self.resets is None:
            self.resets = np.zeros(self.batch, dtype=np.int64)
        if self.bad_denominators is None:
            self.bad_denominators = np.zeros(self.batch, dtype=np.int64)

    @property
    def dim(self) -> int:
        """Number of parameters d."""
        return len(self.theta)

    @property
    def diverged(self):
        """True (per stream) once any reset or bad denominator happened."""
        return (self.resets + self.bad_denominators) > 0


def tri_index(d: int) -> list[tuple[int, int]]:
    """(i, j), j >= i, in the row-major order P's upper triangle is stored."""
    return [(i, j) for i in range(d) for j in range(i, d)]


def _slot(d: int, i: int, j: int) -> int:
    i, j = min(i, j), max(i, j)
    return i * d - i * (i - 1) // 2 + (j - i)


def _check_lam(lam) -> float:
    if not np.isfinite(lam) or not 0.0 < lam <= 1.0:
        raise ValueError(f"lam must lie in (0, 1], got {lam!r}")
    return float(lam)


def rls_init(d: int, *, p0: float, ar, theta0=None, batch: tuple = (),
             form: str = "conventional") -> RlsState:
    """d parameters: theta(0) = theta0 (default 0), P(0) = p0 I (step 1), ``ar`` words of shape
    ``batch``; ``form`` one of :data:`FORMS` (U = I, D = p0 I for 'ud')."""
    if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
        raise ValueError(f"d must be an integer >= 1, got {d!r}")
    if not np.isfinite(p0) or p0 <= 0:
        raise ValueError(f"p0 must be finite and > 0, got {p0!r}")
    th = np.zeros(d) if theta0 is None else np.asarray(theta0, dtype=np.float64)
    if th.shape != (d,) or not np.all(np.isfinite(th)):
        raise ValueError(f"theta0 must be {d} finite values, got {theta0!r}")
    full = np.zeros(batch)
    theta = [ar.encode(full + t) if batch else ar.encode(float(t)) for t in th]
    p = [ar.encode(full + (p0 if i == j else 0.0)) if batch else
         ar.encode(p0 if i == j else 0.0) for i, j in tri_index(d)]
    return RlsState(theta, p, float(p0), tuple(batch), form=form)


def rls_step(state: RlsState, psi: list, y, *, lam: float, ar,
             trace_max: float | None = None):
    """One RLS update (eqs. 8-11) in the state's form (conventional P, or UD factors).

    Parameters
    ----------
    state : RlsState
        theta(k-1), P(k-1) (or its factors) as words; updated in place and returned.
    psi : list of words
        The data vector psi(k) (d words in memory).
    y : word
        The regressand y(k).
    lam : float
        Forgetting factor in (0, 1].
    ar : Arith
        The number format.
    trace_max : float, optional
        Reset P to p0 I when trace(P) exceeds this (counted in ``state.resets``).

    Returns
    -------
    (state, eps) : the updated state and the a-priori error eps(k) as a word.
    """
    lam = _check_lam(lam)
    d = state.dim
    check_words("psi", psi, length=d)
    check_words("y", y)
    regs = [ar.load(w) for w in psi]
    eps = ar.load(y)
    for th, ps in zip(state.theta, regs):
        eps = ar.sub(eps, ar.mul(ps, ar.load(th)))
    eps_w = ar.store(eps)
    if state.form == "ud":
        trace = _ud_update(state, psi, regs, eps_w, lam, ar, trace_max is not None)
        _bound_trace(state, trace, trace_max, ar)
        return state, eps_w
    h = [ar.store(_dot(ar, [state.p[_slot(d, i, j)] for j in range(d)], regs)) for i in range(d)]
    den = ar.const(lam)
    for ps, hw in zip(regs, h):
        den = ar.mac(den, ps, ar.load(hw))
    bad = np.logical_not(ar.gt(den, ar.const(0.0)))
    if np.any(bad):
        den = ar.where(bad, ar.const(1.0), den)
    old_theta = state.theta
    trace = _update(state, h, ar.recip(den), ar.load(eps_w), lam, ar, trace_max is not None)
    if np.any(bad):
        state.theta = [ar.store(ar.where(bad, ar.load(o), ar.load(n)))
                       for o, n in zip(old_theta, state.theta)]
        _reset_p(state, bad, ar)
        state.bad_denominators = state.bad_denominators + bad
    _bound_trace(state, trace, trace_max, ar)
    return state, eps_w


def _bound_trace(state: RlsState, trace, trace_max, ar) -> None:
    """P := p0 I where trace(P) > trace_max (counted in ``state.resets``)."""
    if trace_max is not None:
        big = ar.gt(trace, ar.const(trace_max))
        if np.any(big):
            _reset_p(state, big, ar)
            state.resets = state.resets + big


def _dot(ar, words, regs):
    """sum_j load(words[j]) * regs[j] in one accumulator."""
    acc = ar.mul(ar.load(words[0]), regs[0])
    for w, r in zip(words[1:], regs[1:]):
        acc = ar.mac(acc, ar.load(w), r)
    return acc


def _update(state: RlsState, h: list, r, eps, lam: float, ar, with_trace: bool):
    """theta += g eps; P_ij = (P_ij - g_i h_j) / lam for j >= i; trace(P) if ``with_trace``."""
    d = state.dim
    inv_lam = None if lam == 1.0 else ar.const(1.0 / lam)
    theta, p, trace = [], list(state.p), None
    for i in range(d):
        g = ar.mul(ar.load(h[i]), r)
        theta.append(ar.store(ar.rnd(ar.mac(ar.load(state.theta[i]), g, eps))))
        for j in range(i, d):
            s = _slot(d, i, j)
            v = ar.sub(ar.load(p[s]), ar.mul(g, ar.load(h[j])))
            v = v if inv_lam is None else ar.mul(v, inv_lam)
            if with_trace and i == j:
                trace = v if trace is None else ar.add(trace, v)
            p[s] = ar.store(ar.rnd(v))
    state.theta, state.p = theta, p
    return trace


def _ud_update(state: RlsState, psi: list, regs: list, eps_w, lam: float, ar,
               with_trace: bool):
    """Bierman's UD measurement update with forgetting; returns trace(P) if ``with_trace``.

    f = U^T psi, g_j = D_j f_j, alpha_0 = lam; for j = 0..d-1:
        alpha_j+1 = alpha_j + f_j g_j,   D_j := D_j alpha_j / (alpha_j+1 lam)
        mu = -f_j / alpha_j;  for i < j: U_ij := U_ij + k_i mu,  k_i := k_i + U_ij(old) g_j
        k_j = g_j
    then theta += k eps / alpha_d.  (In the code alpha_j is the running register ``alpha``.)
    """
    d = state.dim
    p, slot = list(state.p), (lambda i, j: _slot(d, i, j))
    f = [psi[0]]                         # f_0 = psi_0: its word already
    for j in range(1, d):
        acc = regs[j]
        for i in range(j):
            acc = ar.mac(acc, ar.load(p[slot(i, j)]), regs[i])
        f.append(ar.store(acc))
    inv_lam = None if lam == 1.0 else ar.const(1.0 / lam)
    alpha, r, k = ar.const(lam), None, []
    for j in range(d):
        fj = ar.load(f[j])
        gj = ar.mul(ar.load(p[slot(j, j)]), fj)
        alpha_prev, r_prev = alpha, r
        alpha = ar.mac(alpha_prev, fj, gj)
        r = ar.recip(alpha)
        if j == 0:                       # D_0 alpha_0 / (alpha_1 lam) = D_0 / alpha_1
            dj = ar.mul(ar.load(p[slot(0, 0)]), r)
        else:
            # D_j (alpha_j / alpha_j+1): the ratio is in (0, 1], so no product exceeds D_j
            # (D_j alpha_j first reached p0 alpha_j at start-up, beyond a fixed format)
            dj = ar.mul(ar.load(p[slot(j, j)]), ar.mul(alpha_prev, r))
            dj = dj if inv_lam is None else ar.mul(dj, inv_lam)
            mu = ar.neg(ar.mul(fj, r_prev))
            for i in range(j):
                u = ar.load(p[slot(i, j)])
                p[slot(i, j)] = ar.store(ar.rnd(ar.mac(u, ar.load(k[i]), mu)))
                k[i] = ar.store(ar.mac(ar.load(k[i]), u, gj))
        p[slot(j, j)] = ar.store(ar.rnd(dj))
        k.append(ar.store(gj))
    eps = ar.load(eps_w)
    state.theta = [ar.store(ar.rnd(ar.mac(ar.load(th), ar.mul(ar.load(kw), r), eps)))
                   for th, kw in zip(state.theta, k)]
    state.p = p
    if not with_trace:
        return None
    trace = None
    for j in range(d):                   # trace(U D U^T) = sum_j D_j (1 + sum_i<j U_ij^2)
        col = ar.const(1.0)
        for i in range(j):
            u = ar.load(p[slot(i, j)])
            col = ar.mac(col, u, u)
        v = ar.mul(ar.load(p[slot(j, j)]), col)
        trace = v if trace is None else ar.add(trace, v)
    return trace


def _reset_p(state: RlsState, cond, ar) -> None:
    """P := p0 I where ``cond`` (per stream); LDFcond + STF per entry."""
    p0, zero = ar.const(state.p0), ar.const(0.0)
    state.p = [ar.store(ar.where(cond, p0 if i == j else zero, ar.load(w)))
               for (i, j), w in zip(tri_index(state.dim), state.p)]


def p_matrix(state: RlsState, *, ar) -> np.ndarray:
    """The full symmetric P of ``state`` decoded from ``ar`` words, shape (d, d, *batch)
    (for the 'ud' form U D U^T in float64, see :func:`ud_factors`)."""
    d = state.dim
    if state.form == "ud":
        u, dd = ud_factors(state, ar=ar)
        return np.einsum("ik...,k...,jk...->ij...", u, dd, u)
    return np.array([[ar.decode(state.p[_slot(d, i, j)]) for j in range(d)] for i in range(d)])


def ud_factors(state: RlsState, *, ar) -> tuple[np.ndarray, np.ndarray]:
    """(U (d, d, *batch) unit upper triangular, D (d, *batch)) of a 'ud' state, decoded."""
    if state.form != "ud":
        raise ValueError(f"ud_factors needs a 'ud' state, got form {state.form!r}")
    d = state.dim
    one, zero = np.ones(state.batch), np.zeros(state.batch)
    u = np.array([[np.asarray(ar.decode(state.p[_slot(d, i, j)]), dtype=np.float64) if j > i else
                   (one if i == j else zero) for j in range(d)] for i in range(d)])
    return u, np.array([np.asarray(ar.decode(state.p[_slot(d, j, j)]), dtype=np.float64)
                        for j in range(d)])


def rls_run(psi, y, *, lam: float, p0: float, ar, trace_max: float | None = None,
            theta0=None, form: str = "conventional") -> tuple[RlsState, np.ndarray]:
    """Run :func:`rls_step` over a record: psi (K, d, *batch), y (K, *batch) as float64.

    ``lam``, ``p0``, ``trace_max``, ``theta0``, ``form`` and ``ar`` as for :func:`rls_init` /
    :func:`rls_step`.  Returns the final state and the theta history (K, d, *batch) as float64
    decodes.
    """
    psi, y = np.asarray(psi, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if psi.ndim < 2 or y.shape != (psi.shape[0],) + psi.shape[2:]:
        raise ValueError(f"psi must be (K, d, ...) and y (K, ...); got {psi.shape}, {y.shape}")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(y))):
        raise ValueError("psi/y: non-finite sample")
    state = rls_init(psi.shape[1], p0=p0, ar=ar, theta0=theta0, batch=y.shape[1:], form=form)
    hist = np.empty(psi.shape)
    for k in range(psi.shape[0]):
        state, _ = rls_step(state, [ar.encode(v) for v in psi[k]], ar.encode(y[k]),
                            lam=lam, ar=ar, trace_max=trace_max)
        hist[k] = [ar.decode(w) for w in state.theta]
    return state, hist


def rls_reference(psi, y, *, lam: float, p0: float, theta0=None) -> np.ndarray:
    """Textbook float64 RLS (numpy, eqs. 8-11, full P): the kernel's oracle.

    psi (K, d) and y (K,) the record; lam, p0, theta0 as for :func:`rls_run`.  Returns theta
    (K, d).
    """
    lam = _check_lam(lam)
    psi, y = np.asarray(psi, dtype=np.float64), np.asarray(y, dtype=np.float64)
    d = psi.shape[1]
    theta = np.zeros(d) if theta0 is None else np.array(theta0, dtype=np.float64)
    p = p0 * np.eye(d)
    hist = np.empty_like(psi)
    for k in range(psi.shape[0]):
        h = p @ psi[k]
        g = h / (lam + psi[k] @ h)
        theta = theta + g * (y[k] - psi[k] @ theta)
        p = (p - np.outer(g, h)) / lam
        p = 0.5 * (p + p.T)
        hist[k] = theta
    return hist
