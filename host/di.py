"""DI ("discriminatory information") feature selection.

Bai et al. 2000, section II, Fig. 7.

For feature k, normal statistics (mu_n, s_n) and fault c statistics (mu_c, s_c) over the
samples of each condition (128 per condition in the paper; s with ``ddof``, default 1):

    A  (mean shift)  |mu_c - mu_n| >= shift * ref,  ref = |mu_n|     ("deviates by 20%")
    B  (separation)  |mu_c - mu_n| >  n_sigma (s_c + s_n)            (the 2-sigma regions
                     [mu - 2s, mu + 2s] are disjoint; touching closed intervals overlap)
    keep(k, c) = A and B

Choices marked [C] (docs/di.md): when |mu_n| <= ``zero_tol`` the 20% is taken of
the normal samples' range (max - min) instead (a relative shift of a zero mean is undefined);
a feature is selected when it discriminates at least one fault (union rule: imbalance and
looseness move different coefficients, so "all faults" would select nothing).  The symmetric
Gaussian divergence J is reported as a ranking score beside the verdicts:
J = (s_n^2/s_c^2 + s_c^2/s_n^2 - 2)/2 + (mu_n - mu_c)^2 (1/s_n^2 + 1/s_c^2)/2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DiVerdict", "DiReport", "di_select", "strongest", "render_di_table"]


@dataclass(frozen=True)
class DiVerdict:
    """The DI test of one feature against one fault."""

    feature: str
    fault: str
    mean_normal: float
    mean_fault: float
    std_normal: float
    std_fault: float
    rel_shift: float        # |mu_c - mu_n| / ref
    relative_to: str        # "mean" or "range" (ref used for the shift)
    gap: float              # |mu_c - mu_n| - n_sigma (s_c + s_n); > 0 means separated
    shift_ok: bool          # test A
    separated: bool         # test B
    divergence: float

    @property
    def keep(self) -> bool:
        """A and B: the feature discriminates this fault from normal."""
        return self.shift_ok and self.separated

    @property
    def direction(self) -> str:
        """Table I notation: '+', '-' or '*'.

        '+' / '-' for a kept increase / decrease, '*' insignificant.
        """
        if not self.keep:
            return "*"
        return "+" if self.mean_fault > self.mean_normal else "-"


@dataclass(frozen=True)
class DiReport:
    """Verdicts per (feature, fault) and the selected features.

    Features are in input order.
    """

    features: tuple[str, ...]
    faults: tuple[str, ...]
    verdicts: dict            # (feature, fault) -> DiVerdict
    selected: tuple[str, ...]
    shift: float
    n_sigma: float

    def signature(self) -> np.ndarray:
        """Boolean (n_features, n_faults) fault-symptom matrix of ``keep``."""
        return np.array([[self.verdicts[f, c].keep for c in self.faults] for f in self.features])

    def selected_indices(self) -> tuple[int, ...]:
        """Column indices of the selected features."""
        return tuple(self.features.index(f) for f in self.selected)


def di_select(samples, feature_names, *, normal: str = "normal", shift: float = 0.2,
              n_sigma: float = 2.0, ddof: int = 1, zero_tol: float = 1e-12) -> DiReport:
    """Run the DI test on per-condition samples.

    Parameters
    ----------
    samples : mapping condition -> array (n_samples, n_features)
        Feature samples per condition; must include ``normal``.
    feature_names : sequence of str
        One name per column.
    normal : str
        The reference condition.
    shift, n_sigma : float
        Test A's relative mean shift (0.2 = 20%) and test B's half-width in standard deviations.
    ddof : int
        Delta degrees of freedom of the standard deviations.
    zero_tol : float
        |mu_n| at or below this uses the normal range as the shift reference.

    Returns
    -------
    DiReport
    """
    names = tuple(str(f) for f in feature_names)
    data = _check_samples(samples, names, normal, ddof)
    faults = tuple(c for c in data if c != normal)
    xn = data[normal]
    verdicts = {(f, c): _verdict(f, c, xn[:, k], data[c][:, k], shift, n_sigma, ddof, zero_tol)
                for k, f in enumerate(names) for c in faults}
    selected = tuple(f for f in names if any(verdicts[f, c].keep for c in faults))
    return DiReport(names, faults, verdicts, selected, float(shift), float(n_sigma))


def strongest(report: DiReport, units, n: int) -> tuple[str, ...]:
    """At most ``n`` of the selected features, every fault keeping its strongest symptoms.

    A kept cell's strength is |mu_c - mu_n| / units[feature], the fault's shift in the units the
    inputs are scaled by (host.scaling: the larger of noise and the restart tolerance), so a
    feature that moves by many within-recording sigmas but less than what varies between
    restarts ranks low.  The features are taken round-robin over the faults, each fault's next
    strongest not yet taken, so no fault loses its symptoms to another's; the result is in
    input order.  [C] (docs/di.md): a cap the recall's cycle budget sets, not the paper's.
    """
    if n < 1:
        raise ValueError(f"n = {n}: at least one input is needed")
    if len(report.selected) <= n:
        return report.selected
    ranked = [sorted((v for (f, c), v in report.verdicts.items() if c == fault and v.keep),
                     key=lambda v: -abs(v.mean_fault - v.mean_normal) / units[v.feature])
              for fault in report.faults]
    taken: list[str] = []
    while len(taken) < n and any(ranked):
        for cells in ranked:
            while cells and cells[0].feature in taken:
                cells.pop(0)
            if cells and len(taken) < n:
                taken.append(cells.pop(0).feature)
    return tuple(f for f in report.selected if f in taken)


def _verdict(feature, fault, xn, xc, shift, n_sigma, ddof, zero_tol) -> DiVerdict:
    mn, mc = float(np.mean(xn)), float(np.mean(xc))
    sn, sc = float(np.std(xn, ddof=ddof)), float(np.std(xc, ddof=ddof))
    dm = abs(mc - mn)
    by_mean = abs(mn) > zero_tol
    ref = abs(mn) if by_mean else float(np.ptp(xn))
    rel = dm / ref if ref > 0 else (np.inf if dm > 0 else 0.0)
    gap = dm - n_sigma * (sc + sn)
    return DiVerdict(feature, fault, mn, mc, sn, sc, float(rel), "mean" if by_mean else "range",
                     float(gap), bool(dm >= shift * ref) and dm > 0, bool(gap > 0),
                     _divergence(mn, sn, mc, sc))


def _divergence(mn, sn, mc, sc) -> float:
    if sn == 0 or sc == 0:
        return 0.0 if (sn == sc and mn == mc) else float("inf")
    vn, vc = sn * sn, sc * sc
    return 0.5 * (vn / vc + vc / vn - 2) + 0.5 * (mn - mc) ** 2 * (1 / vn + 1 / vc)


def _check_samples(samples, names, normal, ddof):
    if normal not in samples:
        raise ValueError(f"no samples for the normal condition {str(normal)!r}")
    if len(samples) < 2:
        raise ValueError("need the normal condition and at least one fault")
    data = {}
    for c, x in samples.items():
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != len(names):
            raise ValueError(f"condition {str(c)!r}: samples must be (n, {len(names)}), "
                             f"got {x.shape}")
        if x.shape[0] < ddof + 2:
            raise ValueError(f"condition {str(c)!r}: {x.shape[0]} samples, "
                             f"need at least {ddof + 2}")
        bad = ~np.all(np.isfinite(x), axis=0)
        if np.any(bad):
            raise ValueError(f"condition {str(c)!r}, "
                             f"feature {names[int(np.flatnonzero(bad)[0])]!r}: "
                             "non-finite samples")
        data[str(c)] = x
    return data


def render_di_table(report: DiReport) -> str:
    """Render the verdict table as text.

    One row per feature, one column per fault (+/-/* as in Table I).

    A rejected cell shows why: 'a' failed the mean shift, 'b' the 2-sigma separation.
    """
    width = max([len(c) for c in report.faults] + [5])
    fw = max([len(f) for f in report.features] + [7])
    head = " ".join(f"{c:>{width}}" for c in report.faults)
    lines = [f"{'feature':<{fw}} {head}  selected"]
    for f in report.features:
        cells = [_cell(report.verdicts[f, c]) for c in report.faults]
        mark = "yes" if f in report.selected else "no"
        lines.append(f"{f:<{fw}} " + " ".join(f"{c:>{width}}" for c in cells) + f"  {mark}")
    lines.append(f"DI: mean shift >= {report.shift:.0%}, {report.n_sigma:g}-sigma regions "
                 f"disjoint; selected {len(report.selected)} of {len(report.features)}: "
                 + ", ".join(report.selected))
    return "\n".join(lines)


def _cell(v: DiVerdict) -> str:
    if v.keep:
        return v.direction
    return "*" + ("a" if not v.shift_ok else "") + ("b" if not v.separated else "")
