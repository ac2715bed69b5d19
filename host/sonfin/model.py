"""The trainable SONFIN state and its float64 forward pass.

Juang & Lin 1998, the six layers.

The forward pass is the same mathematics as ``dsp.sonfin.sonfin_recall`` (one definition: a test
holds the two equal to ~1e-12 on the exported network), vectorized over a batch of patterns:

    u    = R x                                  (layer 1; R = I without the LT option)
    d_k  = (u_j(k) - c_k) / w_k,  q_k = d_k**2  (layer 2: mu_k = exp(-q_k), no factor 2)
    s_i  = sum_j q_{k(i,j)},  F_i = exp(-s_i)   (layer 3)
    F'_i = exp(-min(s_i - s_min, S_CAP))        (same phi_i = F_i / sum F, never 0/0)
    f_oi = a_oi0 + sum_{j in T_i} a_oij x_j     (layer 5; term sets T_i shared by all outputs)
    y_o  = sum_i F'_i f_oi / sum_i F'_i         (layers 4 and 6)

Membership functions are stored per input dimension and shared by rules (aligned clustering):
``rule_mf[i, j]`` is rule i's fuzzy set on input j.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.sonfin import S_CAP
from dsp.sonfin_tables import SonfinNetwork

__all__ = ["SonfinModel", "Forward", "forward", "regressors", "to_network"]


@dataclass
class SonfinModel:
    """Growable SONFIN parameters.

    M fuzzy sets, R rules, O outputs, n inputs.
    """

    n_inputs: int
    n_outputs: int
    centre: np.ndarray          # (M,)
    width: np.ndarray           # (M,) > 0
    mf_input: np.ndarray        # (M,) int
    rule_mf: np.ndarray         # (R, n) int
    terms: np.ndarray           # (R, n) bool: input terms present in rule i's consequent
    a: np.ndarray               # (O, R, 1 + n): a0 then the input coefficients (0 if absent)
    lt: np.ndarray | None = None    # (n, n) linear input transformation, or None

    @classmethod
    def empty(cls, n_inputs: int, n_outputs: int, *, linear_transform: bool = False):
        """A network with no rules and no fuzzy sets."""
        n = n_inputs
        return cls(n, n_outputs, np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64),
                   np.zeros((0, n), dtype=np.int64), np.zeros((0, n), dtype=bool),
                   np.zeros((n_outputs, 0, 1 + n)), np.eye(n) if linear_transform else None)

    @property
    def n_rules(self) -> int:
        """Number of rules R."""
        return int(self.rule_mf.shape[0])

    def sets_per_input(self) -> tuple[int, ...]:
        """Number of fuzzy sets on each input."""
        return tuple(int(c) for c in np.bincount(self.mf_input, minlength=self.n_inputs))

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Layer 1: u = R x (rows of X are patterns)."""
        return X if self.lt is None else X @ self.lt.T


@dataclass(frozen=True)
class Forward:
    """Intermediate values of one forward pass over B patterns."""

    u: np.ndarray       # (B, n)
    d: np.ndarray       # (B, M) (u - c) / w
    s: np.ndarray       # (B, R) summed squared distances
    smin: np.ndarray    # (B,) = -ln max_i F_i
    firing: np.ndarray  # (B, R) F'_i
    total: np.ndarray   # (B,) sum_i F'_i
    f: np.ndarray       # (B, O, R) consequent values
    y: np.ndarray       # (B, O) outputs

    @property
    def phi(self) -> np.ndarray:
        """Normalized firing strengths (B, R) (layer 4)."""
        return self.firing / self.total[:, None]


def forward(model: SonfinModel, X: np.ndarray) -> Forward:
    """The six layers for patterns X (B, n) in float64.

    In the recall kernel's operation order.
    """
    u = model.transform(X)
    d = (u[:, model.mf_input] - model.centre) * (1.0 / model.width)
    q = d * d
    s = q[:, model.rule_mf[:, 0]]
    for j in range(1, model.n_inputs):
        s = s + q[:, model.rule_mf[:, j]]
    smin = s.min(axis=1)
    firing = np.exp(-np.minimum(s - smin[:, None], S_CAP))
    total = firing.sum(axis=1)
    f = model.a[None, :, :, 0] + np.einsum("orj,bj->bor", model.a[:, :, 1:], X)
    y = np.einsum("br,bor->bo", firing, f) * (1.0 / total)[:, None]
    return Forward(u, d, s, smin, firing, total, f, y)


def regressors(phi: np.ndarray, X: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Layer-5 regressor psi (B, D) for parameters ``order``.

    ``order`` is (D, 2) = (rule, column).

    Column 0 is a0 (psi = phi_i), column 1 + j is input j's term (psi = phi_i x_j), so
    y = psi @ theta with theta[p, o] = a[o, order[p, 0], order[p, 1]].
    """
    xa = np.concatenate([np.ones((X.shape[0], 1)), X], axis=1)
    return phi[:, order[:, 0]] * xa[:, order[:, 1]]


def to_network(model: SonfinModel, labels) -> SonfinNetwork:
    """Export as the firmware's network description.

    Term sets are broadcast to every output.
    """
    o, r, n = model.n_outputs, model.n_rules, model.n_inputs
    mask = np.broadcast_to(model.terms[None], (o, r, n)).copy()
    a = model.a.copy()
    a[:, :, 1:][~mask] = 0.0
    return SonfinNetwork(model.mf_input.copy(), model.centre.copy(), model.width.copy(),
                         model.rule_mf.copy(), a, mask, tuple(labels),
                         None if model.lt is None else model.lt.copy())
