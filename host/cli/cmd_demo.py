"""`rotorfdi demo [--quick] [--out DIR]`: the main job on the built-in simulated rotor kit.

1. simulate the kit: a training record per condition and recall restarts (the paper's protocol,
   fewer restarts than `rotorfdi paper`);
2. train SONFIN for case 1 (CT model) and case 2 (DT model) in float64 and export c3x tables;
3. run the c3x firmware model (TMS320C32-60) on the recall records, diagnose every 1.2 s set;
4. print the confusion matrices, the c3x-vs-float64 agreement and the cycle/memory budget, and
   write PNG plots and the tables images to the output folder.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from host.cli.progress import progress

__all__ = ["add_parser", "run"]

RIG = "rotor-kit"


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="run the end-to-end demo on the simulated rotor kit",
                       description=__doc__)
    p.add_argument("--quick", action="store_true", help="one recall restart instead of two")
    p.add_argument("--out", default="rotorfdi-demo", help="output folder (default %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (default %(default)s)")
    p.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    restarts = 1 if args.quick else 2
    n_cond = 6
    from host import plots
    from host.paper import protocol_recordings
    with progress(total=n_cond * (1 + restarts), desc="simulate rotor kit", unit="rec") as bar:
        training, recall = protocol_recordings(RIG, seed=args.seed, restarts=restarts,
                                               progress=bar.update)
    print(f"rotor kit: {len(training)} training records, {len(recall)} recall records of "
          f"{training[0].n / training[0].fs:g} s at {training[0].fs:g} Hz "
          f"({len(recall) * 10} diagnosis sets)\n")
    plots.orbits(training, out / "orbits.png")
    summary = {}
    for model in ("ct", "dt"):
        summary[model] = _case(model, training, recall, out, args.seed)
    print("\nagreement of c3x firmware decisions with the float64 design: "
          + ", ".join(f"{m.upper()} {s:.1%}" for m, s in summary.items()))
    print(f"plots and tables in {out}/  ({time.perf_counter() - start:.0f} s)")
    return 0


def _case(model: str, training, recall, out: Path, seed: int) -> float:
    """Train, export, run the c3x firmware and report one model case; returns the agreement."""
    from firmware_model.loader import load_tables
    from firmware_model.target import Target, TargetConfig
    from host.evaluate import decision_counts, evaluate
    from host.exporter import write_image
    from host.features import SETTLE_S
    from host.paper import paper_config
    from host.report import confusion_text, percent_table
    from host.train import export, train
    cfg = paper_config(model)
    stage = progress(total=3, desc=f"{model.upper()}: train")
    trained = train(training, cfg, seed=seed)
    image = export(trained, "c3x")
    write_image(out / f"tables_{model}_c3x.rfdi", image)
    tables = load_tables(image)
    stage.update(); stage.set_description(f"{model.upper()}: float64 recall")
    ev64 = evaluate(tables, recall)
    stage.update(); stage.set_description(f"{model.upper()}: c3x firmware")
    target = Target(TargetConfig(clock=60, fmt="c3x", settle_s=SETTLE_S))
    target.boot(tables)
    trace = target.run(recall, names=[_name(r) for r in recall])
    stage.update(); stage.close()
    labels = tables.network.labels
    fw_pred = _firmware_predictions(trace, len(recall), ev64)
    fw_conf, fw_und = decision_counts(ev64.true, fw_pred, labels)    # undecided: not a class
    agreement = float(np.mean(fw_pred == ev64.predicted))
    case = "case 1, continuous-time" if model == "ct" else "case 2, discrete-time"
    pct = percent_table(fw_conf, fw_und)
    print(confusion_text(labels, pct if fw_und.sum() else pct[:-1],
                         title=f"{model.upper()} model ({case}): c3x firmware diagnosis, "
                               f"{len(fw_pred)} sets, {int(fw_und.sum())} undecided; "
                               "rows = result, columns = condition"))
    print(f"  float64 host recall accuracy {ev64.accuracy:.1%}; c3x firmware decisions equal to "
          f"float64 in {agreement:.1%}; {trained.network.n_rules} rules on "
          f"{len(trained.selection.names)} DI-selected features; tables {len(image)} bytes")
    isr = trace.isr
    print(f"  C32-60 sample ISR: mean {isr.mean:,.0f}, worst {isr.max:,} of {isr.budget:,} cycles "
          f"({isr.worst_percent:.1f}% worst load), overruns {isr.overruns}; memory "
          + ", ".join(f"{r} {w} words" for r, w in trace.memory.items() if w))
    _plots(model, trained, tables, trace, pct[:len(labels)], training, out)
    return agreement


def _name(rec) -> str:
    return f"{rec.metadata.get('condition')}_r{rec.metadata.get('restart')}"


def _firmware_predictions(trace, n_streams: int, ev) -> np.ndarray:
    """The firmware's window labels in the host evaluation's row order (recording, window)."""
    by_stream = {s: [] for s in range(n_streams)}
    for rec in trace.windows:
        by_stream[rec.stream].append(rec.label)
    pred = []
    for s in dict.fromkeys(ev.recording):
        n = int(np.count_nonzero(ev.recording == s))
        if len(by_stream[s]) < n:
            raise RuntimeError(f"firmware produced {len(by_stream[s])} windows for record {s}, "
                               f"the host {n}")
        pred += by_stream[s][:n]
    return np.array(pred)


def _plots(model, trained, tables, trace, fw_pct, training, out: Path) -> None:
    """``fw_pct``: the firmware's percent table over all windows (undecided row dropped)."""
    from dsp.formats import make_arith
    from host import plots
    from host.features import SETTLE_S, coefficient_names, coefficients
    labels = tables.network.labels
    plots.confusion_heatmap(fw_pct, labels, out / f"confusion_{model}.png",
                            title=f"{model.upper()} model: c3x firmware diagnosis (%)")
    samples = {c: trained.features.x[trained.features.labels == c] for c in labels}
    plots.di_densities(samples, trained.di, out / f"di_{model}.png")
    kernels = {k: (s.mean, s.max) for k, s in trace.kernels.items() if s.calls}
    plots.cycle_budget(kernels, trace.isr.budget, out / f"cycles_{model}.png",
                       title=f"{model.upper()} firmware on a C32-60: cycles per kernel call")
    if model == "ct":
        coef = coefficients(training, tables.config, make_arith("float64"))
        t = np.arange(coef.shape[0]) / tables.config.fs
        plots.coefficient_traces(t, coef, list(coefficient_names("ct")),
                                 [r.metadata["condition"] for r in training],
                                 out / "coefficients_ct.png", settle_s=SETTLE_S,
                                 title="CT process coefficients per condition (paper Fig. 9)")
