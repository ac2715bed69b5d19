"""`rotorfdi bench baseline [--rig R] [--seeds A:B|LIST] [--restarts N] [--variation V]
[--physics P]`: the spectral baseline.

The practitioner's method (host.baseline: order amplitudes at 0.5X-3X, non-synchronous, 55-100
Hz band and overall RMS and DC per probe; a nearest centroid on z-scored features and a random
forest) trained on the paper protocol's training records and recalled on its recall sets
(host.paper.protocol_recordings), for each seed and each classifier: accuracy per seed, mean,
sample standard deviation (ddof=1, null for one seed) and the worst seed; ``best`` names the
classifier of the higher mean (the one to compare against).  No network is trained, so the model
(CT / DT) does not enter; the sets are the protocol's (1.2 s, paper_config).  Default seeds: the
design seeds 1-5 (evaluation seeds 221-240 are only ever reported, once: pass them explicitly).
``--variation`` and ``--physics`` choose the bench as for ``rotorfdi paper``.

JSON: ``rig``, ``variation``, ``physics``, ``seeds``, ``restarts``, ``window``, ``labels``,
``features``, ``best``, and per classifier (``centroid``, ``forest``) ``accuracy_per_seed``,
``accuracy_mean``, ``accuracy_sd``, ``accuracy_min``, ``worst_seed``, ``confusion_per_seed``
([true, predicted] counts).

``rotorfdi paper --baseline`` runs the same code on the very records of its own run.
"""

from __future__ import annotations

from host.baseline import CLASSIFIERS, FEATURE_NAMES, run_baseline, summarise
from host.paper import DESIGN_SEEDS, RESTARTS, paper_config, protocol_recordings

__all__ = ["measure", "main"]


def measure(rig: str = "rotor-kit", seeds=DESIGN_SEEDS, restarts: int = RESTARTS,
            progress=None, variation: str = "paper", physics: str = "jeffcott") -> dict:
    """The JSON object (module docstring).  ``variation``, ``physics``: the bench, as
    host.paper.protocol_recordings; ``progress(seed, Baselines)`` after each seed."""
    window = paper_config("ct").window
    runs, labels = [], None
    for seed in seeds:
        training, recall = protocol_recordings(rig, seed=seed, restarts=restarts,
                                               variation=variation, physics=physics)
        res = run_baseline(training, recall, window=window, seed=seed)
        runs.append(res)
        labels = list(res.centroid.labels)
        if progress is not None:
            progress(seed, res)
    out = {"rig": rig, "variation": variation, "physics": physics, "seeds": list(seeds),
           "restarts": restarts, "window": window,
           "labels": labels, "features": list(FEATURE_NAMES), **summarise(seeds, runs)}
    for name in CLASSIFIERS:
        out[name]["confusion_per_seed"] = [getattr(r, name).confusion.tolist() for r in runs]
    return out


def main(json: bool = False, rig: str = "rotor-kit", seeds=DESIGN_SEEDS,
         restarts: int = RESTARTS, variation: str = "paper", physics: str = "jeffcott") -> dict:
    """Run and print (or return the object for --json)."""
    def line(seed, res):
        print(f"seed {seed:>4}: nearest centroid {res.centroid.accuracy:6.1%}   random forest "
              f"{res.forest.accuracy:6.1%}", flush=True)
    res = measure(rig, tuple(seeds), restarts, progress=None if json else line,
                  variation=variation, physics=physics)
    if not json:
        n = len(res["seeds"])
        print(f"{rig} ({physics}, {variation} variation), {n} seed{'s' * (n != 1)}, "
              f"{restarts} recall restarts, sets of "
              f"{res['window']} samples, {len(res['features'])} features:")
        for name, text in CLASSIFIERS.items():
            r = res[name]
            sd = "" if r["accuracy_sd"] is None else f" +/- {r['accuracy_sd']:.1%} (sample sd)"
            best = "   (best)" if name == res["best"] else ""
            print(f"  {text:<16} accuracy {r['accuracy_mean']:.1%}{sd}, worst seed "
                  f"{r['worst_seed']}: {r['accuracy_min']:.1%}{best}")
    return res
