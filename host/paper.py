"""The paper's protocol (Bai et al. 2000, section III) on a simulated rig, and its tables.

Training stage: one 12 s record per condition (restart 0).  Recall stage: the rig restarted five
times, each 12 s record divided into ten sets, one diagnosis per set: 6 x 5 x 10 = 300
experiments for the rotor kit, 5 x 5 x 10 = 250 for the fan.  Every record here is 2 s longer:
the estimator's settling time (host.features.SETTLE_S) precedes the 12 s that are diagnosed, so
a set is exactly 1.2 s (240 samples at 200 Hz).

Seeds: a simulation seed fixes every random draw of the rigs, faults and sensors.  Design seeds
(DESIGN_SEEDS, 1-5) may be looked at while choosing features and settings; evaluation seeds
(EVALUATION_SEEDS, 221-240) are only ever reported, once, never tuned on.  Seeds 101-110 and
201-220 were the evaluation sets before and are spent: 101-110 were looked at while deciding,
201-220 reported once at the end of issue 26 (docs/results.md).  parse_seeds reads a
``--seeds`` spec, seed_summary the mean, spread and worst seed of per-seed accuracies.

PAPER_TABLES holds Tables II-V as printed (rows: inferred result, columns: true condition, in %);
TABLE_I the sign pattern of Table I (+ increase, - decrease, * insignificant) of each fault's
effect on the mean and standard deviation of the CT coefficients, rotor kit.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from host.features import SETTLE_S, FeatureSet, default_config
from host.recording import Recording
from host.sim import simulate
from host.sim.rigs import get_rig

__all__ = ["PAPER_TABLES", "TABLE_I", "TABLE_I_COLUMNS", "protocol_recordings", "paper_config",
           "table1_signs", "Table1", "DESIGN_SEEDS", "EVALUATION_SEEDS", "parse_seeds",
           "seed_summary"]

RECORD_S, SETS, RESTARTS = 12.0, 10, 5
SIGNIFICANT = 0.2      # Table I: a change of 20 % of the normal value counts (the DI threshold)
DESIGN_SEEDS = (1, 2, 3, 4, 5)   # may be looked at while choosing features / settings
EVALUATION_SEEDS = tuple(range(221, 241))   # only ever reported, once (101-110, 201-220 spent)

_KIT = ("normal", "disturbance", "imbalance", "misalignment", "looseness", "faulty-bearing")
_FAN = ("normal", "imbalance", "misalignment", "looseness", "faulty-bearing")
# Columns are true conditions; rows the inferred result; values in percent (paper Tables II-V).
PAPER_TABLES = {
    ("rotor-kit", "ct"): (_KIT, [[100, 0, 0, 0, 0, 0], [0, 92, 0, 0, 0, 0], [0, 8, 100, 0, 0, 0],
                                 [0, 0, 0, 100, 2, 0], [0, 0, 0, 0, 98, 8], [0, 0, 0, 0, 0, 92]],
                          97.0),
    ("rotor-kit", "dt"): (_KIT, [[100, 0, 0, 0, 0, 0], [0, 100, 0, 0, 0, 0], [0, 0, 98, 0, 0, 0],
                                 [0, 0, 0, 96, 0, 0], [0, 0, 2, 4, 100, 0], [0, 0, 0, 0, 0, 100]],
                          99.0),
    ("fan", "ct"): (_FAN, [[92, 0, 0, 0, 0], [0, 100, 0, 0, 0], [0, 0, 100, 0, 0],
                           [8, 0, 0, 100, 0], [0, 0, 0, 0, 100]], 98.4),
    ("fan", "dt"): (_FAN, [[100, 0, 0, 0, 0], [0, 100, 0, 0, 0], [0, 0, 100, 0, 0],
                           [0, 0, 0, 100, 0], [0, 0, 0, 0, 100]], 100.0),
}
TABLE_I_COLUMNS = tuple(f"{s}({c})" for s in ("mean", "std")
                        for c in ("omega01", "omega02", "xi1", "xi2", "e"))
TABLE_I = {
    "disturbance": "--*+*+++++",
    "imbalance": "+*-*++*-*+",
    "misalignment": "++++++++++",
    "looseness": "*----**---",
    "faulty-bearing": "-*+**+*+*+",
}


def paper_config(model: str, **settings):
    """The FdiConfig of the protocol: sets of 1.2 s at the rig's sample rate."""
    fs = settings.get("fs", 200.0)
    return default_config(model, **{**settings, "window": int(round(RECORD_S / SETS * fs))})


def protocol_recordings(rig: str, *, seed: int, fs: float = 200.0, restarts: int = RESTARTS,
                        progress=None, variation: str = "paper",
                        physics: str = "jeffcott") -> tuple[list[Recording], list[Recording]]:
    """(training, recall) recordings: restart 0 of each condition, then restarts 1..N;
    ``variation`` and ``physics`` as host.sim.simulate."""
    conditions = get_rig(rig).conditions
    seconds = RECORD_S + SETTLE_S
    jobs = [(c, r) for r in range(restarts + 1) for c in conditions]
    recs = []
    for c, r in jobs:
        recs.append(simulate(rig, c, seconds=seconds, seed=seed, restart=r, fs=fs,
                             variation=variation, physics=physics))
        if progress is not None:
            progress()
    n = len(conditions)
    return recs[:n], recs[n:]


@dataclass(frozen=True)
class Table1:
    """Sign of each fault's effect on each CT feature, ours beside the paper's."""

    columns: tuple[str, ...]
    ours: dict[str, str]
    paper: dict[str, str]

    @property
    def agreeing(self) -> int:
        """Cells where our sign equals the paper's."""
        return sum(a == b for f in self.paper if f in self.ours
                   for a, b in zip(self.ours[f], self.paper[f]))

    @property
    def cells(self) -> int:
        return sum(len(v) for f, v in self.paper.items() if f in self.ours)


def table1_signs(feats: FeatureSet) -> Table1:
    """Table I from CT window features: + / - when the mean over a fault's windows moves by at
    least 20 % of the normal mean, * otherwise."""
    cols = [feats.names.index(c) for c in TABLE_I_COLUMNS]
    normal = feats.x[feats.labels == "normal"][:, cols].mean(axis=0)
    ours = {}
    for fault in TABLE_I:
        rows = feats.x[feats.labels == fault]
        if not len(rows):
            continue
        change = (rows[:, cols].mean(axis=0) - normal) / np.abs(normal)
        ours[fault] = "".join("+" if d >= SIGNIFICANT else "-" if d <= -SIGNIFICANT else "*"
                              for d in change)
    return Table1(TABLE_I_COLUMNS, ours, TABLE_I)


def parse_seeds(spec: str) -> tuple[int, ...]:
    """Seeds of a ``--seeds`` spec: ``A:B`` (A..B inclusive) or a comma list ``1,2,5`` (one
    integer is a list of one).  Seeds are integers >= 0, a list holds no repeats.  A bad spec
    raises ValueError with a one-line message."""
    text = spec.strip()
    hint = "give A:B (inclusive range) or a comma list such as 1,2,5"
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 2 or not all(_is_int(p) for p in parts):
            raise ValueError(f"--seeds {spec!r}: not a range of two integers; {hint}")
        a, b = (int(p) for p in parts)
        if b < a:
            raise ValueError(f"--seeds {spec!r}: the range ends ({b}) before it starts ({a}); "
                             f"{hint}")
        seeds = tuple(range(a, b + 1))
    else:
        parts = text.split(",")
        if not all(_is_int(p) for p in parts):
            raise ValueError(f"--seeds {spec!r}: not a list of integers; {hint}")
        seeds = tuple(int(p) for p in parts)
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"--seeds {spec!r}: a seed is repeated; {hint}")
    if min(seeds) < 0:
        raise ValueError(f"--seeds {spec!r}: seeds are integers >= 0")
    return seeds


def _is_int(text: str) -> bool:
    return re.fullmatch(r"\s*-?[0-9]+\s*", text) is not None


def seed_summary(seeds, accuracies) -> dict:
    """mean, sample sd (ddof=1; None for one seed), min and the worst seed of per-seed
    accuracies."""
    acc = np.asarray(accuracies, dtype=float)
    if acc.size == 0 or acc.size != len(seeds):
        raise ValueError("one accuracy per seed is needed")
    worst = int(np.argmin(acc))
    return {"mean": float(acc.mean()), "sd": float(acc.std(ddof=1)) if acc.size >= 2 else None,
            "min": float(acc[worst]), "worst_seed": int(seeds[worst])}
