"""Fixed-step exponential integrator for the modal model of ross_rotor, compiled with numba.

State x = (q, q'), x' = A x + B u with A = [[0, I], [-K_r, -C_r(W)]], B = [[0], [I]] and
u = b^T f the modal force. The force is taken piecewise linear in time (first-order hold):
x_{k+1} = E x_k + (P0 - P1) u_k + P1 u_{k+1}, E = e^{Ah}, P0 = int_0^h e^{As} ds B,
P1 = (1/h) int_0^h e^{As} (h - s) ds B (Van Loan's block exponential). This is exact for the
linear rotor at any step, so the overdamped bearing modes cost nothing.

The loose pedestal is piecewise linear: while bearing B is above the kink the rotor is a second
linear system (K - dK beta beta^T, C - dC beta beta^T, constant force -dK kink beta), with its
own exact step; the system is chosen by the state at the start of each step. The friction
wheel force is predicted from the zero-order-hold state and corrected once (Heun). Defect
impulses are jumps of q' by beta^T (-J) at their grid step (beta: bearing B's y row of Phi).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.linalg import expm

from . import ross_faults as rf
from .ross_rotor import ModalModel

__all__ = ["discretise", "integrate"]


def discretise(model: ModalModel, speed: float, h: float, dk: float = 0.0, dc: float = 0.0):
    """(E, P0 - P1, P1) of the module docstring at shaft speed W, step h; dk, dc lifted."""
    m = model.k.shape[0]
    n = 2 * m
    beta = np.outer(model.b[rf.Y_B], model.b[rf.Y_B])
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:m, m:n] = np.eye(m)
    big[m:n, :m] = -(model.k - dk * beta)
    big[m:n, m:n] = -(model.c(speed) - dc * beta)
    big[m:n, n:n + m] = np.eye(m)
    big[n:n + m, n + m:] = np.eye(m) / h
    ex = expm(big * h)
    e, p0, p1 = ex[:n, :n], ex[:n, n:n + m], ex[:n, n + m:]
    return np.ascontiguousarray(e), np.ascontiguousarray(p0 - p1), np.ascontiguousarray(p1)


@njit(cache=True)
def _wheel(x, m, b, t, w, p, out):
    """Friction-wheel point forces (8,): penalty normal force up, Coulomb friction along x."""
    out[:] = 0.0
    if p[rf.N0] > 0.0:
        y_d = b[rf.Y_D] @ x[:m]
        runout = p[rf.ED] * np.cos(p[rf.WD] * t + p[rf.PSID])
        normal = p[rf.N0] + p[rf.KC] * (p[rf.YREF] - y_d + runout)
        if normal > 0.0:
            slip = p[rf.RDISC] * w + b[rf.X_D] @ x[m:] - p[rf.VW]
            out[rf.Y_D] = normal
            out[rf.X_D] = -p[rf.MU] * normal * np.tanh(slip / p[rf.VEPS])


@njit(cache=True)
def _run(x0, e, pd, p1, u_lift, b, u_known, t, w, p, kick_step, kick_ns):
    n, m = u_known.shape[0], b.shape[1]
    ys = np.empty((n, 8))
    x = x0.copy()
    f_nl = np.zeros(8)
    j = 0
    while j < kick_step.shape[0] and kick_step[j] <= 0:
        x[m:] -= b[rf.Y_B] * kick_ns[j]
        j += 1
    for i in range(n):
        ys[i] = b @ x[:m]
        if i == n - 1:
            break
        s = 1 if ys[i, rf.Y_B] > p[rf.KINK] else 0
        _wheel(x, m, b, t[i], w[i], p, f_nl)
        u_now = u_known[i] + b.T @ f_nl + u_lift[s]
        base = e[s] @ x + pd[s] @ u_now
        x_new = base + p1[s] @ (u_known[i + 1] + b.T @ f_nl + u_lift[s])
        if p[rf.N0] > 0.0:
            _wheel(x_new, m, b, t[i + 1], w[i + 1], p, f_nl)
            x_new = base + p1[s] @ (u_known[i + 1] + b.T @ f_nl + u_lift[s])
        while j < kick_step.shape[0] and kick_step[j] == i + 1:
            x_new[m:] -= b[rf.Y_B] * kick_ns[j]
            j += 1
        x = x_new
    return ys


def integrate(model: ModalModel, speed: float, t: np.ndarray, w: np.ndarray,
              f_points: np.ndarray, p: np.ndarray, x0: np.ndarray, kick_step: np.ndarray,
              kick_ns: np.ndarray) -> np.ndarray:
    """Displacements at POINTS (n, 8) in m from the undeformed axis, for point forces (n, 8)."""
    h = float(t[1] - t[0])
    loose = bool(np.isfinite(p[rf.KINK]))
    sets = [discretise(model, speed, h)]
    sets.append(discretise(model, speed, h, p[rf.DK], p[rf.DC]) if loose else sets[0])
    e, pd, p1 = (np.ascontiguousarray(np.stack(a)) for a in zip(*sets))
    u_lift = np.zeros((2, model.k.shape[0]))
    if loose:
        u_lift[1] = -p[rf.DK] * p[rf.KINK] * model.b[rf.Y_B]
    u_known = np.ascontiguousarray(f_points @ model.b + model.gravity)
    return _run(np.asarray(x0, float), e, pd, p1, u_lift, np.ascontiguousarray(model.b),
                u_known, np.asarray(t, float), np.asarray(w, float), p,
                np.asarray(kick_step, np.int64), np.asarray(kick_ns, float))
