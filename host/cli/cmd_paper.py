"""`rotorfdi paper --rig rotor-kit|fan --model ct|dt [--seed N | --seeds A:B|1,2,5] [--baseline]
[--variation paper|plant] [--physics jeffcott|ross] [--json]`: the paper's protocol, Tables I-V.

Simulates the training records (one per condition) and the five recall restarts, trains SONFIN
on the training stage, diagnoses the 10 sets of every recall record with the host float64
recall on float64-exported tables and with the c3x arithmetic (the firmware's) on c3x-exported
tables, and prints the confusion matrix in the layout of the paper's Tables II-V beside the
paper's own, and Table I's sign pattern.  Apart, the float64 recall on the c3x-rounded tables:
how many of its decisions equal the float64-table run (what table rounding alone changes).

Seeds: ``--seed N`` runs one simulation seed (default 1); ``--seeds A:B`` runs seeds A..B
inclusive, ``--seeds 1,2,5`` a list.  Design seeds 1-5 may be looked at while choosing features
and settings; evaluation seeds 221-240 are only ever reported, once (an accuracy quoted as a
result is a mean over evaluation seeds no design choice looked at; 101-110 and 201-220 are
spent).  With
several seeds each seed gets one line (float64 accuracy, c3x accuracy, c3x = float64 agreement),
then the mean, the sample standard deviation (ddof=1), the worst seed beside the paper's number,
and the mean confusion table over the seeds.

The bench: ``--variation paper`` (default) restarts the same machine, as the paper did;
``--variation plant`` varies machines and installations of the rig's design (host.sim: severity
U(0.5, 1), residual unbalance, speed, stiffness, damping, probe sensitivity and DC gap).
``--physics ross`` simulates a ROSS finite-element rotor instead of the Jeffcott rotor (the
``ross`` extra).

``--baseline``: the practitioner's spectral baseline (host.baseline: order amplitudes, band
levels and DC per probe; a nearest centroid and a random forest), trained and recalled on the
very same simulated records in the same run, both classifiers reported beside ours.

``--json``: one object on stdout (with ``variation`` and ``physics``).  ``accuracy`` is the
seed's (one seed) or the mean over the seeds; ``seeds``, ``accuracy_per_seed``,
``accuracy_mean``, ``accuracy_sd`` (null for one seed), ``accuracy_min``, ``worst_seed``,
``c3x_accuracy_per_seed``, ``agreement_per_seed``, ``selected_features_per_seed`` always;
``confusion`` is the mean over the seeds, % of each true condition's sets with rows = true
condition, columns = result (the keys ``rows`` and ``columns`` say so; the same orientation as
``evaluate --json``), ``c3x_accuracy`` and ``agreement_with_float64`` the means.
``agreement_c3x_tables_in_float64`` is the mean over the seeds of the fraction of sets where the
float64 recall on the c3x-rounded tables decides as on the float64 tables
(``agreement_c3x_tables_in_float64_per_seed`` per seed).  One seed also keeps
``selected_features`` and ``table1_agreement``.  ``--baseline`` adds ``baseline``: ``best`` (the
classifier of the higher mean accuracy) and per classifier (``centroid``, ``forest``)
``accuracy_per_seed``, ``accuracy_mean``, ``accuracy_sd``, ``accuracy_min``, ``worst_seed`` and
``confusion`` (mean, %, oriented as ``confusion``).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from host.cli.progress import progress
from host.report import confusion_text, percent_table, table1_text
from host.sim import PHYSICS, VARIATIONS

__all__ = ["add_parser", "run", "run_protocol"]


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce the paper's protocol and Tables I-V",
                       description=__doc__)
    p.add_argument("--rig", choices=("rotor-kit", "fan"), default="rotor-kit")
    p.add_argument("--model", choices=("ct", "dt"), default="ct")
    p.add_argument("--seed", type=int, default=None, help="one simulation seed (default 1)")
    p.add_argument("--seeds", metavar="A:B|LIST", default=None,
                   help="several seeds: A:B (inclusive) or a comma list 1,2,5; design seeds "
                        "1-5, evaluation seeds 221-240")
    p.add_argument("--baseline", action="store_true",
                   help="also run the practitioner's spectral baseline on the same records")
    p.add_argument("--restarts", type=int, default=5,
                   help="recall restarts (the paper: 5; fewer for a quick look)")
    p.add_argument("--paper-features", action="store_true",
                   help="the paper's features only (the coefficients' mean and std, without "
                        "the order-tracked 1X / 2X amplitudes)")
    p.add_argument("--variation", choices=VARIATIONS, default="paper",
                   help="paper: the same machine restarted (default); plant: machines and "
                        "installations of one design")
    p.add_argument("--physics", choices=PHYSICS, default="jeffcott",
                   help="jeffcott: the Jeffcott rotor (default); ross: a ROSS finite-element "
                        "rotor (the ross extra)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run_protocol(rig: str, model: str, seed: int, *, restarts: int = 5, quiet: bool = False,
                 orders: bool = True, variation: str = "paper",
                 physics: str = "jeffcott") -> dict:
    """Run the whole protocol; returns the result object: the float64 evaluation on float64
    tables, the c3x one on c3x tables, and the float64 one on the c3x tables
    (``float64_c3x_tables``).  ``orders`` False: the paper's features only; ``variation``,
    ``physics``: the bench (host.paper.protocol_recordings)."""
    from firmware_model.loader import load_tables
    from host.evaluate import evaluate
    from host.features import extract
    from host.paper import PAPER_TABLES, paper_config, protocol_recordings, table1_signs
    from host.train import export, train
    cfg = paper_config(model, orders=orders)
    n_cond = len(PAPER_TABLES[(rig, model)][0])
    with progress(total=(1 + restarts) * n_cond, desc="simulate", unit="rec",
                  quiet=quiet) as bar:
        training, recall = protocol_recordings(rig, seed=seed, restarts=restarts,
                                               progress=bar.update, variation=variation,
                                               physics=physics)
    stages = progress(total=5, desc="train", quiet=quiet)
    trained = train(training, cfg, seed=seed)
    stages.update(); stages.set_description("export")
    tables64 = load_tables(export(trained, "float64"))
    tables = load_tables(export(trained, "c3x"))
    stages.update(); stages.set_description("recall float64")
    feats = extract(recall, tables64.config)
    ev64 = evaluate(tables64, recall, feats=feats)
    stages.update(); stages.set_description("recall float64, c3x tables")
    ev64_c3x_tables = evaluate(tables, recall, feats=feats)
    stages.update(); stages.set_description("recall c3x")
    evc3x = evaluate(tables, recall, fmt="c3x")
    stages.update(); stages.close()
    result = {"rig": rig, "model": model, "trained": trained, "tables": tables,
              "tables_float64": tables64, "float64": ev64, "c3x": evc3x,
              "float64_c3x_tables": ev64_c3x_tables, "training": training, "recall": recall}
    if model == "ct" and rig == "rotor-kit":          # the paper's Table I is the kit's
        result["table1"] = table1_signs(extract(training + recall, cfg))
    return result


def run(args) -> int:
    from host.baseline import run_baseline
    from host.paper import PAPER_TABLES, parse_seeds
    if args.restarts < 1:
        print("rotorfdi paper: error: --restarts must be at least 1", file=sys.stderr)
        return 2
    if args.seed is not None and args.seeds is not None:
        print("rotorfdi paper: error: give --seed N or --seeds A:B|LIST, not both", file=sys.stderr)
        return 2
    try:
        seeds = parse_seeds(args.seeds) if args.seeds is not None else (
            (1 if args.seed is None else args.seed),)
    except ValueError as exc:
        print(f"rotorfdi paper: error: {exc}", file=sys.stderr)
        return 2
    labels, paper, paper_avg = PAPER_TABLES[(args.rig, args.model)]
    runs = []
    for seed in seeds:
        res = run_protocol(args.rig, args.model, seed, restarts=args.restarts, quiet=args.json,
                           orders=not args.paper_features, variation=args.variation,
                           physics=args.physics)
        one = _seed_result(res, labels, seed)
        if args.baseline:
            one["baseline"] = run_baseline(res["training"], res["recall"],
                                           window=res["trained"].config.window, seed=seed)
        runs.append(one)
        if not args.json:
            if len(seeds) == 1:
                _print_one(args, one, labels, paper)
            else:
                print(_seed_line(one))
    out = _combined(args, seeds, runs, labels, paper_avg)
    if args.json:
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
    elif len(seeds) > 1:
        _print_summary(args, out, labels, paper, paper_avg)
    return 0


def _seed_result(res: dict, labels, seed: int) -> dict:
    """What one seed's run leaves for the report (the records and network are dropped)."""
    ev, evc, evt = res["float64"], res["c3x"], res["float64_c3x_tables"]
    return {"seed": seed, "accuracy": ev.accuracy, "c3x_accuracy": evc.accuracy,
            "agreement": float(np.mean(ev.predicted == evc.predicted)),
            "agreement_c3x_tables": float(np.mean(ev.predicted == evt.predicted)),
            "n_sets": len(ev.true),
            "percent": percent_table(_reorder(ev, labels)),
            "selected": list(res["trained"].selection.names), "table1": res.get("table1")}


def _seed_line(one: dict) -> str:
    line = (f"seed {one['seed']:>4}: float64 accuracy {one['accuracy']:6.1%}   c3x accuracy "
            f"{one['c3x_accuracy']:6.1%}   c3x = float64 in {one['agreement']:6.1%} of "
            f"{one['n_sets']} sets")
    if "baseline" in one:
        b = one["baseline"]
        line += f"   baseline: centroid {b.centroid.accuracy:6.1%}, forest {b.forest.accuracy:6.1%}"
    return line


def _print_one(args, one: dict, labels, paper) -> None:
    """One seed: the table as in the paper, the c3x line, the features, Table I."""
    table = {("rotor-kit", "ct"): "II", ("rotor-kit", "dt"): "III", ("fan", "ct"): "IV",
             ("fan", "dt"): "V"}[(args.rig, args.model)]
    print(confusion_text(labels, one["percent"], paper,
                         title=f"Table {table}: {args.rig}{_bench_text(args)}, "
                               f"{args.model.upper()} model, {one['n_sets']} experiments "
                               f"(ours/paper), seed {one['seed']}"))
    print(f"c3x firmware arithmetic: accuracy {one['c3x_accuracy']:.1%}, decisions equal to "
          f"float64 in {one['agreement']:.1%} of {one['n_sets']} sets")
    print(f"float64 recall on the c3x-rounded tables: decisions equal to the float64 tables in "
          f"{one['agreement_c3x_tables']:.1%} of {one['n_sets']} sets")
    if "baseline" in one:
        b = one["baseline"]
        print(f"spectral baseline (orders 0.5X-3X, non-synchronous, 55-100 Hz and overall RMS, "
              f"DC), same records: nearest centroid {b.centroid.accuracy:.1%}, random forest "
              f"{b.forest.accuracy:.1%}")
    print(f"selected features ({len(one['selected'])}): " + ", ".join(one["selected"]))
    if one["table1"] is not None:
        print()
        print(table1_text(one["table1"]))


def _combined(args, seeds, runs: list[dict], labels, paper_avg) -> dict:
    """The JSON object (module docstring); also what the several-seed summary prints."""
    from host.paper import seed_summary
    acc = [r["accuracy"] for r in runs]
    summary = seed_summary(seeds, acc)
    out = {"rig": args.rig, "model": args.model, "restarts": args.restarts,
           "variation": args.variation, "physics": args.physics,
           "accuracy": summary["mean"],
           "confusion": np.mean([r["percent"] for r in runs], axis=0).T.round(1).tolist(),
           "rows": "true condition", "columns": "result",
           "labels": list(labels), "paper_accuracy": round(paper_avg / 100.0, 4),
           "agreement_with_float64": float(np.mean([r["agreement"] for r in runs])),
           "c3x_accuracy": float(np.mean([r["c3x_accuracy"] for r in runs])),
           "order_features": not args.paper_features,
           "seeds": list(seeds), "accuracy_per_seed": acc, "accuracy_mean": summary["mean"],
           "accuracy_sd": summary["sd"], "accuracy_min": summary["min"],
           "worst_seed": summary["worst_seed"],
           "c3x_accuracy_per_seed": [r["c3x_accuracy"] for r in runs],
           "agreement_per_seed": [r["agreement"] for r in runs],
           "agreement_c3x_tables_in_float64": float(np.mean([r["agreement_c3x_tables"]
                                                             for r in runs])),
           "agreement_c3x_tables_in_float64_per_seed": [r["agreement_c3x_tables"] for r in runs],
           "selected_features_per_seed": [r["selected"] for r in runs]}
    if len(runs) == 1:
        t1 = runs[0]["table1"]
        out["selected_features"] = runs[0]["selected"]
        out["table1_agreement"] = None if t1 is None else {"agreeing": t1.agreeing,
                                                           "cells": t1.cells}
    if args.baseline:
        out["baseline"] = _baseline_summary(seeds, [r["baseline"] for r in runs], labels)
    return out


def _baseline_summary(seeds, baselines: list, labels) -> dict:
    """``baseline`` of the JSON object: host.baseline.summarise and each mean confusion."""
    from host.baseline import CLASSIFIERS, summarise
    out = summarise(seeds, baselines)
    for name in CLASSIFIERS:
        out[name]["confusion"] = np.mean([percent_table(_reorder(getattr(b, name), labels))
                                          for b in baselines], axis=0).T.round(1).tolist()
    return out


def _print_summary(args, out: dict, labels, paper, paper_avg) -> None:
    n = len(out["seeds"])
    print(f"\n{args.rig}{_bench_text(args)}, {args.model.upper()} model, {n} seeds "
          f"({_seed_text(out['seeds'])}):")
    print(f"  ours     accuracy {_mean_sd(out['accuracy_mean'], out['accuracy_sd'])}, worst seed "
          f"{out['worst_seed']}: {out['accuracy_min']:.1%}   (paper: {paper_avg:.1f}%)")
    print(f"  c3x      accuracy {out['c3x_accuracy']:.1%} mean, decisions equal to float64 in "
          f"{out['agreement_with_float64']:.1%} of the sets (mean), lowest seed "
          f"{min(out['agreement_per_seed']):.1%}")
    print(f"  float64 on c3x-rounded tables: decisions equal to the float64 tables in "
          f"{out['agreement_c3x_tables_in_float64']:.1%} of the sets (mean), lowest seed "
          f"{min(out['agreement_c3x_tables_in_float64_per_seed']):.1%}")
    if "baseline" in out:
        from host.baseline import CLASSIFIERS
        for name, text in CLASSIFIERS.items():
            b = out["baseline"][name]
            best = ", the better" if name == out["baseline"]["best"] else ""
            print(f"  {name:<8} accuracy {_mean_sd(b['accuracy_mean'], b['accuracy_sd'])}, worst "
                  f"seed {b['worst_seed']}: {b['accuracy_min']:.1%}   (spectral baseline: "
                  f"orders, band RMS, DC; {text}{best}, same records)")
    print()
    print(confusion_text(labels, np.asarray(out["confusion"]).T, paper,
                         title=f"mean confusion over {n} seeds (ours/paper)"))


def _bench_text(args) -> str:
    """`` (ROSS rotor, plant variation)`` and the like; nothing for the paper's own bench."""
    parts = (["ROSS rotor"] if args.physics == "ross" else []) + (
        ["plant variation"] if args.variation == "plant" else [])
    return f" ({', '.join(parts)})" if parts else ""


def _mean_sd(mean: float, sd) -> str:
    return f"{mean:.1%}" + ("" if sd is None else f" +/- {sd:.1%} (sample sd)")


def _seed_text(seeds) -> str:
    s = list(seeds)
    if s == list(range(s[0], s[-1] + 1)) and len(s) > 1:
        return f"{s[0]}:{s[-1]}"
    return ",".join(map(str, s))


def _reorder(ev, labels) -> np.ndarray:
    """The evaluation's confusion in the paper's condition order."""
    idx = [ev.labels.index(c) for c in labels]
    return ev.confusion[np.ix_(idx, idx)]
