"""SONFIN training: structure and parameter learning.

Simultaneous, as in Juang & Lin 1998.

Per pattern, in a shuffled order drawn from an explicit Generator (docs/sonfin.md §3.1):

1. layers 1-3 forward; structure step (host.sonfin.structure.grow_rule) while structure
   learning is on: maybe one new rule with new or shared fuzzy sets and a singleton consequent;
2. the six layers forward;
3. the premise gradient of E = 1/2 ||d - y||**2 at the current parameters;
4. RLS update of the consequents (host.sonfin.learning.ConsequentRls);
5. the back-propagation step on centres, widths (and R with the LT option).

At the end of each epoch: F_in(t) = max(f_in_min, f_in f_in_decay**t) and
rho(t) = max(rho_min, rho rho_decay**t) decay, and when the epoch MSE changed by less than
``plateau`` (relative) the consequent term check (structure step (d)) runs on the training set.
Multi-class: one output per class with one-hot targets; the decision is the largest output.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dsp.sonfin_tables import SonfinNetwork
from host.sonfin.learning import ConsequentRls, premise_gradient, premise_step
from host.sonfin.model import SonfinModel, forward, to_network
from host.sonfin.structure import grow_rule, select_terms

__all__ = ["TrainingError", "TrainingReport", "train_sonfin", "render_training_report"]


class TrainingError(RuntimeError):
    """Training diverged or produced an unusable network."""


@dataclass(frozen=True)
class TrainingReport:
    """Per-epoch record of one training run.

    Each list has one entry per epoch.
    """

    rules_created: list[int]
    rules_total: list[int]
    sets_per_input: list[tuple[int, ...]]
    sets_reused: list[int]
    terms_added: list[int]
    mse: list[float]
    accuracy: list[float]
    f_in: list[float]
    rho: list[float]
    elapsed_s: float

    @property
    def epochs(self) -> int:
        """Number of epochs run."""
        return len(self.mse)


@dataclass
class _Tally:
    created: int = 0
    reused: int = 0


def train_sonfin(X, y, *, labels, rng: np.random.Generator, epochs: int = 10,
                 sigma_init: float = 0.6, sigma_max: float | None = None, beta: float = 0.5,
                 f_in: float = 0.2, f_in_decay: float = 0.5, f_in_min: float = 0.01,
                 rho: float = 0.8, rho_decay: float = 0.95, rho_min: float = 0.5,
                 structure_epochs: int | None = None, lam: float = 1.0, alpha: float = 1e3,
                 eta: float = 0.01, sigma_min: float = 1e-3, linear_transform: bool = False,
                 eta_lt: float = 0.001, term_threshold: float = 0.02, plateau: float = 0.01
                 ) -> tuple[SonfinNetwork, TrainingReport]:
    """Train a multi-class SONFIN on scaled features.

    Parameters
    ----------
    X : array (N, n)
        Scaled input features (host.scaling).
    y : array (N,) int
        Class index of each pattern, 0 <= y < len(labels).
    labels : sequence of str
        Class names, one output each.
    rng : numpy.random.Generator
        Draws the presentation order of every epoch (the only randomness).
    epochs, structure_epochs : int
        Passes over the data; structure learning in the first ``structure_epochs`` (all if None).
    sigma_init, sigma_max, beta : float
        First-rule width, width cap (default sigma_init), overlap degree in -beta ln F_J.
    f_in, f_in_decay, f_in_min : float
        Rule-generation threshold F_in(0), its per-epoch factor and floor.
    rho, rho_decay, rho_min : float
        Fuzzy-set similarity criterion rho(0), its per-epoch factor and floor.
    lam, alpha : float
        RLS forgetting factor and the initial S scale (S(0) = alpha I, and per new parameter).
    eta, sigma_min : float
        Back-propagation rate for centres and widths; width floor.
    linear_transform, eta_lt : bool, float
        SONFIN-LT: a global learned R (from I) before layer 2, and its rate.
    term_threshold, plateau : float
        ERR needed to add a consequent term; relative MSE change that counts as a plateau.

    Returns
    -------
    (SonfinNetwork, TrainingReport)
    """
    hp = dict(sigma_init=sigma_init, sigma_max=sigma_init if sigma_max is None else sigma_max,
              beta=beta, f_in=f_in, f_in_decay=f_in_decay, f_in_min=f_in_min, rho=rho,
              rho_decay=rho_decay, rho_min=rho_min, alpha=alpha, eta=eta, sigma_min=sigma_min,
              eta_lt=eta_lt, term_threshold=term_threshold, plateau=plateau, lam=lam)
    _check_hyper(epochs, structure_epochs, hp)
    X, D = _check_inputs(X, y, labels)
    model = SonfinModel.empty(X.shape[1], D.shape[1], linear_transform=linear_transform)
    rls = ConsequentRls(D.shape[1], lam=lam, alpha=alpha)
    rec = {k: [] for k in TrainingReport.__dataclass_fields__ if k != "elapsed_s"}
    start, last_mse = time.perf_counter(), None
    for t in range(epochs):
        structure = structure_epochs is None or t < structure_epochs
        last_mse = _epoch(model, rls, X, D, rng.permutation(len(X)), t, structure, last_mse,
                          hp, rec)
    return to_network(model, labels), TrainingReport(**rec, elapsed_s=time.perf_counter() - start)


def _epoch(model, rls, X, D, order, t, structure, last_mse, hp, rec) -> float:
    """One pass in ``order``, then the epoch-end checks.

    Appends to ``rec``; returns the MSE.
    """
    thr = max(hp["f_in_min"], hp["f_in"] * hp["f_in_decay"] ** t)
    sim = max(hp["rho_min"], hp["rho"] * hp["rho_decay"] ** t)
    tally = _Tally()
    with np.errstate(over="ignore", invalid="ignore"):   # checked below, reported as such
        for p in order:
            _present(model, rls, X[p], D[p], structure, tally, thr, sim, hp)
        fw = forward(model, X)
    mse = float(np.mean((D - fw.y) ** 2))
    if not (np.isfinite(mse) and np.all(np.isfinite(rls.S))):
        raise TrainingError(f"training diverged in epoch {t + 1}: non-finite outputs or "
                            "RLS covariance (check eta, alpha, lam)")
    added = []
    if last_mse is not None and abs(last_mse - mse) <= hp["plateau"] * last_mse:
        added = select_terms(model, fw.phi, X, D, rls.order, rls.theta,
                             threshold=hp["term_threshold"])
        for i, j, _ in added:
            rls.grow(i, 1 + j, np.zeros(D.shape[1]))
    _record(rec, model, tally, len(added), mse,
            float(np.mean(fw.y.argmax(axis=1) == D.argmax(axis=1))), thr, sim)
    return mse


def _present(model, rls, x, d, structure, tally, f_in, rho, hp):
    """Steps 1-5 of the module docstring for one pattern."""
    fw = forward(model, x[None]) if model.n_rules else None
    if structure:
        smin = None if fw is None else float(fw.smin[0])
        g = grow_rule(model, model.transform(x[None])[0], d, smin, f_in=f_in, rho=rho,
                      beta=hp["beta"], sigma_init=hp["sigma_init"], sigma_max=hp["sigma_max"])
        if g.created:
            rls.grow(model.n_rules - 1, 0, d)
            tally.created += 1
            tally.reused += g.reused_sets
            fw = forward(model, x[None])
    if fw is None:
        return
    grad = premise_gradient(model, x, d, fw) if hp["eta"] > 0 else None
    rls.step(model, fw.phi[0], x, d)
    if grad is not None:
        premise_step(model, grad, eta=hp["eta"], eta_lt=hp["eta_lt"], sigma_min=hp["sigma_min"])


_SPEC = {   # name -> (valid, requirement)
    "sigma_init": (lambda v: v > 0, "> 0"), "sigma_max": (lambda v: v > 0, "> 0"),
    "beta": (lambda v: v > 0, "> 0"), "f_in": (lambda v: 0 < v < 1, "in (0, 1)"),
    "f_in_decay": (lambda v: 0 < v <= 1, "in (0, 1]"),
    "f_in_min": (lambda v: 0 < v < 1, "in (0, 1)"),
    "rho": (lambda v: 0 < v <= 1, "in (0, 1]"), "rho_decay": (lambda v: 0 < v <= 1, "in (0, 1]"),
    "rho_min": (lambda v: 0 < v <= 1, "in (0, 1]"), "lam": (lambda v: 0 < v <= 1, "in (0, 1]"),
    "alpha": (lambda v: v > 0, "> 0"), "eta": (lambda v: v >= 0, ">= 0"),
    "sigma_min": (lambda v: v > 0, "> 0"), "eta_lt": (lambda v: v >= 0, ">= 0"),
    "term_threshold": (lambda v: 0 < v <= 1, "in (0, 1]"), "plateau": (lambda v: v >= 0, ">= 0"),
}


def _check_hyper(epochs, structure_epochs, hp) -> None:
    """Reject an out-of-range hyperparameter by name."""
    for name, value in (("epochs", epochs), ("structure_epochs", structure_epochs)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < (1 if name == "epochs" else 0)):
            raise ValueError(f"{name} must be an integer >= {1 if name == 'epochs' else 0}, "
                             f"got {value!r}")
    for name, (valid, need) in _SPEC.items():
        v = hp[name]
        if not (isinstance(v, (int, float)) and np.isfinite(v) and valid(v)):
            raise ValueError(f"{name} must be {need}, got {v!r}")


def _record(rec, model, tally, n_added, mse, acc, thr, sim):
    rec["rules_created"].append(tally.created)
    rec["rules_total"].append(model.n_rules)
    rec["sets_per_input"].append(model.sets_per_input())
    rec["sets_reused"].append(tally.reused)
    rec["terms_added"].append(n_added)
    rec["mse"].append(mse)
    rec["accuracy"].append(acc)
    rec["f_in"].append(thr)
    rec["rho"].append(sim)


def _check_inputs(X, y, labels):
    """Validate and build one-hot targets D (N, O)."""
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y)
    if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] < 1:
        raise ValueError(f"X must be (N, n) with N, n >= 1, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        bad = sorted({int(j) for j in np.argwhere(~np.isfinite(X))[:, 1]})
        raise ValueError(f"X has non-finite values in feature column(s) {bad}")
    o = len(labels)
    if o < 2:
        raise ValueError(f"need at least 2 class labels, got {list(labels)}")
    if y.shape != (X.shape[0],) or not np.issubdtype(y.dtype, np.integer) \
            or np.any((y < 0) | (y >= o)):
        raise ValueError(f"y must be {X.shape[0]} class indices in [0, {o})")
    missing = [labels[c] for c in range(o) if not np.any(y == c)]
    if missing:
        raise ValueError(f"no training patterns for class(es) {missing}")
    return X, np.eye(o)[y]


def render_training_report(report: TrainingReport) -> str:
    """The report as a text table, one line per epoch."""
    head = f"{'epoch':>5} {'new':>4} {'rules':>5} {'sets/input':>14} {'terms+':>6} " \
           f"{'F_in':>6} {'rho':>5} {'mse':>9} {'acc':>6}"
    lines = [head]
    for t in range(report.epochs):
        sets = ",".join(str(s) for s in report.sets_per_input[t])
        lines.append(f"{t + 1:>5} {report.rules_created[t]:>4} {report.rules_total[t]:>5} "
                     f"{sets:>14} {report.terms_added[t]:>6} {report.f_in[t]:>6.3f} "
                     f"{report.rho[t]:>5.2f} {report.mse[t]:>9.5f} {report.accuracy[t]:>6.3f}")
    lines.append(f"elapsed {report.elapsed_s:.2f} s")
    return "\n".join(lines)
