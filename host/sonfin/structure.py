"""SONFIN structure learning.

Aligned clustering, fuzzy-set reuse, consequent term growth.

Juang & Lin 1998 as reconstructed in docs/sonfin.md §3 (tags there):

(a) rule generation: for pattern u with F_J = max_i F_i(u) <= F_in(t), a new rule is centred at u
    with width sigma_new = min(-beta ln F_J, sigma_max) in every dimension (the cap is the [P]
    fix: uncapped widths swallow the input space); the first rule gets sigma_init.
(b) fuzzy-set reuse per dimension: the new set (u_j, sigma_new) is compared with every set on
    input j by E(A, B) = |A n B| / |A u B| of the area-preserving isosceles triangles of half-base
    sqrt(pi) sigma (Lin & Lee 1996); E_max > rho(t) reuses the most similar set, otherwise a
    new set is made.  If every dimension reuses and the tuple is an existing rule, no rule is
    added [C] (it would be a duplicate).
(c) the new rule's consequent is the singleton a0 = d(t), its one-hot target [C].
(d) term growth: candidate regressors p_ij = phi_i x_j, orthogonalized against the present
    regressors (Gram-Schmidt / OLS), scored by the error-reduction ratio
    ERR = sum_o (w^T r_o)**2 / (w^T w sum_o r_o^T r_o) (Chen, Cowan & Grant 1991; the share of
    the residual energy of all outputs the term removes [C]); the best is added while
    ERR >= threshold, at most one term per rule per check, re-orthogonalizing after each pick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from host.sonfin.model import SonfinModel, regressors

__all__ = ["similarity", "RuleGrowth", "grow_rule", "select_terms"]

_SQRT_PI = float(np.sqrt(np.pi))


def similarity(m1, s1, m2, s2):
    """Similarity E(A, B) of two Gaussian fuzzy sets.

    (m1, s1), (m2, s2) via their triangles, elementwise, in [0, 1].
    """
    m1, s1, m2, s2 = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64)
                                           for v in (m1, s1, m2, s2)))
    swap = m1 < m2                                 # the closed form wants m1 >= m2
    m1, m2 = np.where(swap, m2, m1), np.where(swap, m1, m2)
    s1, s2 = np.where(swap, s2, s1), np.where(swap, s1, s2)
    dm, diff = m2 - m1, _SQRT_PI * (s1 - s2)
    inter = _h2(dm + _SQRT_PI * (s1 + s2)) / (2 * _SQRT_PI * (s1 + s2))
    same = diff == 0
    safe = np.where(same, 1.0, diff)
    inter = inter + np.where(same, 0.0, _h2(dm + diff) / (-2 * safe) + _h2(dm - diff) / (2 * safe))
    return inter / (_SQRT_PI * (s1 + s2) - inter)


def _h2(z):
    """max(z, 0)**2, the h**2 of the closed form."""
    return np.maximum(z, 0.0) ** 2


@dataclass(frozen=True)
class RuleGrowth:
    """What one structure step did."""

    created: bool
    new_sets: int
    reused_sets: int


def grow_rule(model: SonfinModel, u: np.ndarray, target: np.ndarray, smin: float | None, *,
              f_in: float, rho: float, beta: float, sigma_init: float,
              sigma_max: float) -> RuleGrowth:
    """Structure steps (a)-(c) for one pattern.

    u is in the transformed input space; grows ``model`` in place.

    ``smin`` is -ln max_i F_i(u) (None when there are no rules yet).
    """
    if smin is not None and not smin >= -np.log(f_in):
        return RuleGrowth(False, 0, 0)
    sigma = sigma_init if smin is None else min(beta * smin, sigma_max)
    ks, new, reused = [], 0, 0
    for j, uj in enumerate(u):
        on_j = np.flatnonzero(model.mf_input == j)
        e = similarity(uj, sigma, model.centre[on_j], model.width[on_j])
        if on_j.size and e.max() > rho:
            ks.append(int(on_j[np.argmax(e)]))
            reused += 1
        else:
            ks.append(_add_set(model, j, uj, sigma))
            new += 1
    if new == 0 and np.any(np.all(model.rule_mf == ks, axis=1)):
        return RuleGrowth(False, 0, 0)
    model.rule_mf = np.vstack([model.rule_mf, [ks]])
    model.terms = np.vstack([model.terms, np.zeros((1, model.n_inputs), dtype=bool)])
    a_new = np.zeros((model.n_outputs, 1, 1 + model.n_inputs))
    a_new[:, 0, 0] = target
    model.a = np.concatenate([model.a, a_new], axis=1)
    return RuleGrowth(True, new, reused)


def _orthonormal_basis(Phi: np.ndarray) -> np.ndarray:
    """Orthonormal basis of span(Phi) by Gram-Schmidt.

    Each column is orthogonalized twice.

    A column whose remainder is below 1e-10 of its norm is dependent and skipped.  (Column by
    column in numpy: LAPACK's threaded QR is 30x slower on this 2-core class under load.)
    """
    basis = np.zeros((Phi.shape[0], 0))
    for col in Phi.T:
        w = col
        for _ in range(2):
            w = w - basis @ (basis.T @ w)
        norm, ref = np.linalg.norm(w), np.linalg.norm(col)
        if norm > 1e-10 * ref and norm > 0:
            basis = np.column_stack([basis, w / norm])
    return basis


def _add_set(model: SonfinModel, j: int, centre: float, width: float) -> int:
    model.centre = np.append(model.centre, centre)
    model.width = np.append(model.width, width)
    model.mf_input = np.append(model.mf_input, j)
    return len(model.centre) - 1


def select_terms(model: SonfinModel, phi: np.ndarray, X: np.ndarray, D: np.ndarray,
                 order: np.ndarray, theta: np.ndarray, *, threshold: float,
                 max_terms: int | None = None) -> list[tuple[int, int, float]]:
    """Structure step (d): add significant consequent terms.

    On a window phi (N, R), X (N, n), targets D (N, O); marks ``model.terms``.

    Returns the added (rule, input, ERR) in the order chosen.  The caller grows the RLS.
    """
    Phi = regressors(phi, X, order)
    r = D - Phi @ theta
    Q = _orthonormal_basis(Phi)
    cand = [(i, j) for i in range(model.n_rules) for j in range(model.n_inputs)
            if not model.terms[i, j]]
    added: list[tuple[int, int, float]] = []
    limit = model.n_rules if max_terms is None else max_terms
    while cand and len(added) < limit:
        P = np.stack([phi[:, i] * X[:, j] for i, j in cand], axis=1)
        W = P - Q @ (Q.T @ P)
        ww, pp = (W * W).sum(axis=0), (P * P).sum(axis=0)
        ok = ww > 1e-10 * np.maximum(pp, np.finfo(float).tiny)
        err = np.where(ok, ((W.T @ r) ** 2).sum(axis=1) / np.where(ok, ww, 1.0), 0.0)
        err = err / max(float((r * r).sum()), np.finfo(float).tiny)
        best = int(np.argmax(err))
        if err[best] < threshold:
            break
        (i, j), w = cand[best], W[:, best]
        model.terms[i, j] = True
        added.append((i, j, float(err[best])))
        q = w / np.sqrt(ww[best])
        Q = np.column_stack([Q, q])
        r = r - np.outer(q, q @ r)
        cand = [c for c in cand if c[0] != i]
    return added
