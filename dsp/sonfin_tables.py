"""The SONFIN network as the firmware holds it: flat arrays, shared membership functions.

This is the one description of a trained network that the trainer (host) produces, the recall
kernel (dsp.sonfin) runs and the table ABI (firmware_model.tables) serializes.  Arrays are float64
here; the table image quantizes them to the target format.

Layers (Juang & Lin 1998; docs/sonfin.md §1):
  u = R x (optional linear transformation, ``lt``), mu_k = exp(-(u_j(k) - c_k)**2 / w_k**2) for
  membership function k on input j(k) = ``mf_input[k]``, rule i fires
  F_i = prod_j mu_{rule_mf[i, j]}, phi_i = F_i / sum F, output o:
  y_o = sum_i phi_i (a[o, i, 0] + sum_j a[o, i, 1 + j] x_j) where only the terms with
  ``term_mask[o, i, j]`` are present (the rest are exactly 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SonfinNetwork"]


@dataclass(frozen=True)
class SonfinNetwork:
    """A trained SONFIN: n inputs, M membership functions, R rules, O outputs (one per class)."""

    mf_input: np.ndarray      # (M,) int: which input each membership function reads
    mf_centre: np.ndarray     # (M,) float
    mf_width: np.ndarray      # (M,) float, > 0
    rule_mf: np.ndarray       # (R, n) int: the membership function of rule i on input j
    consequent: np.ndarray    # (O, R, 1 + n) float: a0 then the coefficient of each input
    term_mask: np.ndarray     # (O, R, n) bool: which input terms each consequent has
    labels: tuple[str, ...]   # (O,) class names, the decision is the largest output
    lt: np.ndarray | None = None   # (n, n) float linear input transformation, or None

    def __post_init__(self) -> None:
        n = self.n_inputs
        m, r, o = len(self.mf_centre), self.n_rules, len(self.labels)
        checks = (   # evaluated in order, each only if the ones before hold
            ("mf_input", lambda: self.mf_input.shape == (m,)
             and np.all((0 <= self.mf_input) & (self.mf_input < n))),
            ("mf_width", lambda: self.mf_width.shape == (m,) and np.all(self.mf_width > 0)),
            ("rule_mf", lambda: self.rule_mf.shape == (r, n)
             and np.all((0 <= self.rule_mf) & (self.rule_mf < m))),
            ("rule_mf inputs",
             lambda: np.all(self.mf_input[self.rule_mf] == np.arange(n)[None, :])),
            ("consequent", lambda: self.consequent.shape == (o, r, 1 + n)),
            ("term_mask", lambda: self.term_mask.shape == (o, r, n)
             and self.term_mask.dtype == bool),
            ("masked terms are zero",
             lambda: np.all(self.consequent[:, :, 1:][~self.term_mask] == 0)),
            ("lt", lambda: self.lt is None or self.lt.shape == (n, n)),
            ("finite", lambda: all(np.all(np.isfinite(a))
                                   for a in (self.mf_centre, self.mf_width, self.consequent))),
        )
        if r < 1 or o < 1:
            raise ValueError("inconsistent SONFIN network: no rules or no outputs")
        for name, ok in checks:
            if not ok():
                raise ValueError(f"inconsistent SONFIN network: {name}")

    @property
    def n_inputs(self) -> int:
        return int(self.rule_mf.shape[1])

    @property
    def n_rules(self) -> int:
        return int(self.rule_mf.shape[0])

    @property
    def n_outputs(self) -> int:
        return len(self.labels)
