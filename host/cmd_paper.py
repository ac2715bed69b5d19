"""`rotorfdi paper --rig rotor-kit|fan --model ct|dt [--json]`: the paper's protocol, Tables I-V.

Simulates the training records (one per condition) and the five recall restarts, trains SONFIN
on the training stage, diagnoses the 10 sets of every recall record with the host float64
recall and with the c3x arithmetic (the firmware's), and prints the confusion matrix in the
layout of the paper's Tables II-V beside the paper's own, and Table I's sign pattern.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from tqdm import tqdm

from firmware_model.loader import load_tables
from host.evaluate import evaluate
from host.features import extract
from host.paper import PAPER_TABLES, paper_config, protocol_recordings, table1_signs
from host.report import confusion_text, percent_table, table1_text
from host.train import export, train

__all__ = ["add_parser", "run", "run_protocol"]


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce the paper's protocol and Tables I-V",
                       description=__doc__)
    p.add_argument("--rig", choices=("rotor-kit", "fan"), default="rotor-kit")
    p.add_argument("--model", choices=("ct", "dt"), default="ct")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (default %(default)s)")
    p.add_argument("--restarts", type=int, default=5,
                   help="recall restarts (the paper: 5; fewer for a quick look)")
    p.add_argument("--paper-features", action="store_true",
                   help="the paper's features only (the coefficients' mean and std, without "
                        "the order-tracked 1X / 2X amplitudes)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run_protocol(rig: str, model: str, seed: int, *, restarts: int = 5, quiet: bool = False,
                 orders: bool = True) -> dict:
    """Run the whole protocol; returns the result object (also used by the demo).  ``orders``
    False: the paper's features only."""
    cfg = paper_config(model, orders=orders)
    n_cond = len(PAPER_TABLES[(rig, model)][0])
    with tqdm(total=(1 + restarts) * n_cond, desc="simulate", unit="rec", disable=quiet,
              file=sys.stderr) as bar:
        training, recall = protocol_recordings(rig, seed=seed, restarts=restarts,
                                               progress=bar.update)
    stages = tqdm(total=4, desc="train", disable=quiet, file=sys.stderr)
    trained = train(training, cfg, seed=seed)
    stages.update(); stages.set_description("export")
    tables = load_tables(export(trained, "c3x"))
    stages.update(); stages.set_description("recall float64")
    ev64 = evaluate(tables, recall)
    stages.update(); stages.set_description("recall c3x")
    evc3x = evaluate(tables, recall, fmt="c3x")
    stages.update(); stages.close()
    result = {"rig": rig, "model": model, "trained": trained, "tables": tables,
              "float64": ev64, "c3x": evc3x, "training": training, "recall": recall}
    if model == "ct" and rig == "rotor-kit":          # the paper's Table I is the kit's
        result["table1"] = table1_signs(extract(training + recall, cfg))
    return result


def run(args) -> int:
    if args.restarts < 1:
        print("rotorfdi paper: error: --restarts must be at least 1", file=sys.stderr)
        return 2
    res = run_protocol(args.rig, args.model, args.seed, restarts=args.restarts, quiet=args.json,
                       orders=not args.paper_features)
    labels, paper, paper_avg = PAPER_TABLES[(args.rig, args.model)]
    ev, evc = res["float64"], res["c3x"]
    ours = percent_table(_reorder(ev, labels))
    agreement = float(np.mean(ev.predicted == evc.predicted))
    t1 = res.get("table1")
    if args.json:
        out = {"accuracy": ev.accuracy, "confusion": ours.round(1).tolist(), "labels": list(labels),
               "paper_accuracy": round(paper_avg / 100.0, 4), "agreement_with_float64": agreement,
               "c3x_accuracy": evc.accuracy, "order_features": not args.paper_features,
               "selected_features": list(res["trained"].selection.names),
               "table1_agreement": None if t1 is None else {"agreeing": t1.agreeing, "cells": t1.cells}}
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
        return 0
    table = {("rotor-kit", "ct"): "II", ("rotor-kit", "dt"): "III", ("fan", "ct"): "IV",
             ("fan", "dt"): "V"}[(args.rig, args.model)]
    n_exp = len(ev.true)
    print(confusion_text(labels, ours, paper, title=f"Table {table}: {args.rig}, {args.model.upper()} "
                         f"model, {n_exp} experiments (ours/paper)"))
    print(f"c3x firmware arithmetic: accuracy {evc.accuracy:.1%}, decisions equal to float64 in "
          f"{agreement:.1%} of {n_exp} sets")
    print(f"selected features ({len(res['trained'].selection.names)}): "
          + ", ".join(res["trained"].selection.names))
    if t1 is not None:
        print()
        print(table1_text(t1))
    return 0


def _reorder(ev, labels) -> np.ndarray:
    """The evaluation's confusion in the paper's condition order."""
    idx = [ev.labels.index(c) for c in labels]
    return ev.confusion[np.ix_(idx, idx)]
