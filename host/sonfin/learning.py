"""SONFIN parameter learning: RLS and back-propagation.

RLS for the consequents, back-propagation for the premises.

Consequents (docs/sonfin.md §3; Juang & Lin 1998): with psi the layer-5 regressor
(``host.sonfin.model.regressors``) and theta (D, O) one column per output,

    h = S psi,   k = h / (lam + psi^T h),   e = d - theta^T psi
    theta <- theta + k e^T,   S <- (S - k h^T) / lam           (S symmetrized after each step)

One S serves every output because all outputs share the regressor (term sets are shared) [C].
S(0) = alpha I; a new parameter enters with theta = its initial value and an S block alpha I.

Premises: E = 1/2 sum_o (d_o - y_o)**2, e_o = d_o - y_o, phi_i = F_i / sum F,

    dE/ds_i  = sum_o e_o (f_oi - y_o) phi_i            (zero for a rule held at the S_CAP cap)
    dE/dc_k  = -2 d_k / w_k * G_k,   dE/dw_k = -2 d_k**2 / w_k * G_k,   G_k = sum_{i uses k} dE/ds_i
    dE/du_j  = sum_{k on j} 2 d_k / w_k * G_k,       dE/dR_jl = dE/du_j x_l   (LT option)

Shared fuzzy sets sum the gradient over every rule that uses them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.sonfin import S_CAP
from host.sonfin.model import Forward, SonfinModel, forward, regressors

__all__ = ["ConsequentRls", "PremiseGradient", "premise_gradient", "premise_step"]


class ConsequentRls:
    """RLS over the present consequent parameters.

    Parameters are kept in the order they were created.
    """

    def __init__(self, n_outputs: int, *, lam: float, alpha: float):
        if not 0.0 < lam <= 1.0:
            raise ValueError(f"lam must lie in (0, 1], got {lam!r}")
        if not alpha > 0.0:
            raise ValueError(f"alpha must be > 0, got {alpha!r}")
        self.lam, self.alpha = float(lam), float(alpha)
        self.order = np.zeros((0, 2), dtype=np.int64)      # (D, 2): (rule, column)
        self.theta = np.zeros((0, n_outputs))
        self.S = np.zeros((0, 0))

    def grow(self, rule: int, column: int, value) -> None:
        """Append parameter a[:, rule, column].

        Initial ``value`` (O,), S block alpha.
        """
        d = len(self.order)
        self.order = np.vstack([self.order, [[rule, column]]])
        self.theta = np.vstack([self.theta, np.asarray(value, dtype=np.float64)[None]])
        S = np.zeros((d + 1, d + 1))
        S[:d, :d] = self.S
        S[d, d] = self.alpha
        self.S = S

    def update(self, psi: np.ndarray, d: np.ndarray) -> np.ndarray:
        """One RLS step; returns the a-priori error.

        Regressor psi (D,), target d (O,).
        """
        h = self.S @ psi
        k = h / (self.lam + psi @ h)
        e = d - psi @ self.theta
        self.theta = self.theta + np.outer(k, e)
        S = (self.S - np.outer(k, h)) / self.lam
        self.S = 0.5 * (S + S.T)
        return e

    def write(self, model: SonfinModel) -> None:
        """Copy theta into the model's consequent array."""
        model.a[:, self.order[:, 0], self.order[:, 1]] = self.theta.T

    def step(self, model: SonfinModel, phi: np.ndarray, x: np.ndarray, d: np.ndarray):
        """Update from one pattern's phi (R,) and x (n,)."""
        e = self.update(regressors(phi[None], x[None], self.order)[0], d)
        self.write(model)
        return e


@dataclass(frozen=True)
class PremiseGradient:
    """Premise gradients of E = 1/2 ||d - y||**2.

    dE/dc (M,), dE/dw (M,) and dE/dR (n, n) or None.
    """

    centre: np.ndarray
    width: np.ndarray
    lt: np.ndarray | None


def premise_gradient(model: SonfinModel, x: np.ndarray, d: np.ndarray,
                     fw: Forward | None = None) -> PremiseGradient:
    """Back-propagated gradient of one pattern's error.

    The equations are in the module docstring.

    ``fw`` is the forward pass of ``x`` alone at the current parameters, if already computed.
    """
    fw = forward(model, x[None]) if fw is None else fw
    e, y, f = d - fw.y[0], fw.y[0], fw.f[0]
    live = (fw.s[0] - fw.smin[0]) < S_CAP
    g_s = (e[:, None] * (f - y[:, None])).sum(axis=0) * fw.phi[0] * live
    n, m = model.n_inputs, len(model.centre)
    G = np.bincount(model.rule_mf.ravel(), weights=np.repeat(g_s, n), minlength=m)
    dk = fw.d[0]
    g_c = -2.0 * dk / model.width * G
    g_w = -2.0 * dk * dk / model.width * G
    g_lt = None
    if model.lt is not None:
        g_u = np.bincount(model.mf_input, weights=-g_c, minlength=n)
        g_lt = np.outer(g_u, x)
    return PremiseGradient(g_c, g_w, g_lt)


def premise_step(model: SonfinModel, grad: PremiseGradient, *, eta: float, eta_lt: float,
                 sigma_min: float) -> None:
    """Gradient step on centres, widths and R.

    Widths are floored at sigma_min.
    """
    model.centre = model.centre - eta * grad.centre
    model.width = np.maximum(sigma_min, model.width - eta * grad.width)
    if grad.lt is not None:
        model.lt = model.lt - eta_lt * grad.lt
