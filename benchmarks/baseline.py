"""`rotorfdi bench baseline [--rig R] [--seeds A:B|LIST] [--restarts N]`: the spectral baseline.

The practitioner's method (host.baseline: order amplitudes at 0.5X-3X, non-synchronous, 55-100
Hz band and overall RMS per probe, nearest centroid on z-scored features) trained on the paper
protocol's training records and recalled on its recall sets (host.paper.protocol_recordings),
for each seed: accuracy per seed, mean, sample standard deviation (ddof=1, null for one seed)
and the worst seed.  No network is trained, so the model (CT / DT) does not enter; the sets are
the protocol's (1.2 s, paper_config).  Default seeds: the design seeds 1-5 (evaluation seeds,
101 and up, are only ever reported: pass them explicitly).

``rotorfdi paper --baseline`` runs the same code on the very records of its own run.
"""

from __future__ import annotations

from host.baseline import run_baseline
from host.paper import DESIGN_SEEDS, RESTARTS, paper_config, protocol_recordings, seed_summary

__all__ = ["measure", "main"]


def measure(rig: str = "rotor-kit", seeds=DESIGN_SEEDS, restarts: int = RESTARTS,
            progress=None) -> dict:
    """{rig, seeds, restarts, window, accuracy_per_seed, accuracy_mean, accuracy_sd,
    accuracy_min, worst_seed, labels, confusion_per_seed}."""
    window = paper_config("ct").window
    acc, confusions, labels = [], [], None
    for seed in seeds:
        training, recall = protocol_recordings(rig, seed=seed, restarts=restarts)
        res = run_baseline(training, recall, window=window)
        acc.append(res.accuracy)
        confusions.append(res.confusion.tolist())
        labels = list(res.labels)
        if progress is not None:
            progress(seed, res.accuracy)
    s = seed_summary(seeds, acc)
    return {"rig": rig, "seeds": list(seeds), "restarts": restarts, "window": window,
            "accuracy_per_seed": acc, "accuracy_mean": s["mean"], "accuracy_sd": s["sd"],
            "accuracy_min": s["min"], "worst_seed": s["worst_seed"], "labels": labels,
            "confusion_per_seed": confusions}


def main(json: bool = False, rig: str = "rotor-kit", seeds=DESIGN_SEEDS,
         restarts: int = RESTARTS) -> dict:
    """Run and print (or return the object for --json)."""
    def line(seed, acc):
        print(f"seed {seed:>4}: baseline accuracy {acc:6.1%}", flush=True)
    res = measure(rig, tuple(seeds), restarts, progress=None if json else line)
    if not json:
        sd = "" if res["accuracy_sd"] is None else f" +/- {res['accuracy_sd']:.1%} (sample sd)"
        n = len(res["seeds"])
        print(f"{rig}, {n} seed{'s' * (n != 1)}, {restarts} recall restarts, sets of "
              f"{res['window']} samples: accuracy {res['accuracy_mean']:.1%}{sd}, worst seed "
              f"{res['worst_seed']}: {res['accuracy_min']:.1%}")
    return res
