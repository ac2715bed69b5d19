"""A small symmetric positive semi-definite solve over ``dsp.formats.base``: Cholesky with a
pivot floor, then forward and back substitution -- the normal equations of a joint
least-squares fit (dsp.orders) at a window end.

For G = L L^T (G of order D, entries given on demand), column by column j = 0 .. D-1
[Golub & Van Loan, Matrix Computations, 4th ed., Algorithm 4.2.1 (gaxpy Cholesky)]:

    p_j    = G_jj - sum_{k<j} L_jk^2                     the pivot (L_jj^2)
    r_j    = rsqrt(p_j) if p_j > floor else 0            1 / L_jj, the C3x has no divide
    L_ij   = (G_ij - sum_{k<j} L_ik L_jk) r_j            i > j

then G x = b as L z = b, L^T x = z:

    z_j    = (b_j - sum_{k<j} L_jk z_k) r_j
    x_j    = (z_j - sum_{i>j} L_ij x_i) r_j              j = D-1 .. 0

A pivot at or below ``floor`` means column j of G is (numerically) a combination of the
columns before it: r_j = 0 zeroes L's column j below the diagonal, z_j and x_j, which is the
Cholesky factorisation of G with row and column j deleted -- the least-squares fit without that
basis function, its coefficient 0 [Higham, Accuracy and Stability of Numerical Algorithms, 2nd
ed., §10.3, complete pivoting's rank-revealing stop, applied in the given order].  Without a
dropped pivot the computed x solves (G + dG) x = b with |dG| <= gamma_{D+1} |L| |L^T| (Higham
Theorem 10.3 and 10.4, gamma_n = n u / (1 - n u)), i.e. a backward error of (D + 1) u of G's
scale plus the rsqrt's relative error (dsp.formats.elementary) on each pivot.

Schedule (C3x): L's strict lower triangle D (D - 1) / 2 words and the D words r_j stored as
computed (STF; each entry read back by LDF where used); z_j overwrites nothing (D words per
right-hand side), x_j stored over z_j (z_j is read only by its own x_j).  Per pivot: j MPYF +
j SUBF (the squares), CMPF + LDFcond (the floor, rsqrt's argument 1 where dropped), rsqrt,
LDFcond (r_j = 0 where dropped), STF; per L_ij: j MPYF + j SUBF, MPYF by r_j, STF.  Per right-
hand side: D (D - 1) / 2 MPYF and SUBF each way, D MPYF by r_j each way, 2 D STF.
"""

from __future__ import annotations

__all__ = ["cholesky", "forward", "backward"]


def cholesky(entry, d: int, *, ar, floor: float) -> tuple[list, list]:
    """(L, r) of the matrix whose (i, j) entry (i >= j) the callable ``entry(i, j)`` returns as a
    register: ``L[i][j]`` words for j < i (``L[i]`` a list of i words) and ``r[j]`` = 1 / L_jj
    words, 0 where the pivot is at or below ``floor``."""
    lower, inv = [[] for _ in range(d)], []
    one, zero, lim = ar.const(1.0), ar.const(0.0), ar.const(floor)
    for j in range(d):
        p = entry(j, j)
        for k in range(j):
            ljk = ar.load(lower[j][k])
            p = ar.sub(p, ar.mul(ljk, ljk))
        ok = ar.gt(p, lim)
        r = ar.where(ok, ar.rsqrt(ar.where(ok, p, one)), zero)
        inv.append(ar.store(r))
        for i in range(j + 1, d):
            g = entry(i, j)
            for k in range(j):
                g = ar.sub(g, ar.mul(ar.load(lower[i][k]), ar.load(lower[j][k])))
            lower[i].append(ar.store(ar.mul(g, r)))
    return lower, inv


def forward(lower: list, inv: list, b: list, *, ar) -> list:
    """z words of L z = b (``b`` registers), from :func:`cholesky`'s words."""
    z = []
    for j, bj in enumerate(b):
        v = bj
        for k in range(j):
            v = ar.sub(v, ar.mul(ar.load(lower[j][k]), ar.load(z[k])))
        z.append(ar.store(ar.mul(v, ar.load(inv[j]))))
    return z


def backward(lower: list, inv: list, z: list, *, ar) -> list:
    """x words of L^T x = z, from :func:`cholesky`'s and :func:`forward`'s words."""
    d = len(z)
    x = [None] * d
    for j in range(d - 1, -1, -1):
        v = ar.load(z[j])
        for i in range(j + 1, d):
            v = ar.sub(v, ar.mul(ar.load(lower[i][j]), ar.load(x[i])))
        x[j] = ar.store(ar.mul(v, ar.load(inv[j])))
    return x
