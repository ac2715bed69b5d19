"""`rotorfdi train DIR_OR_FILES --model ct|dt --format F --out TABLES [--report DIR]`.

The training stage on your recordings (one or more per condition, the condition named in each
file's metadata): float64 features through the firmware's own kernels, the DI selection, input
scaling, SONFIN structure and parameter learning, then the network-tables image for the chosen
number format, written whole or not at all.  Every recording gives its condition an equal
share of the 128 training windows per condition (ceil(128 / R) each of R recordings); the
command prints how many windows it took from each.  ``--restart 0`` keeps only restart 0 of a
`rotorfdi simulate --all-conditions` folder (the paper's training stage).

``--report DIR`` adds a held-out accuracy (host.train.heldout): leave one recording out where a
condition has several recordings, the last third of the recording held out where it has one;
each fold retrains everything (features, DI, scaling, SONFIN) without its held-out windows.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from host.di import render_di_table
from host.exporter import write_image
from host.features import default_config
from host.inputs import read_recordings
from host.progress import progress
from host.report import confusion_text, percent_table
from host.sonfin.train import TrainingError, render_training_report
from host.train import export, heldout, heldout_split, recording_name, train

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train SONFIN on recordings and export network tables",
                       description=__doc__)
    p.add_argument("inputs", nargs="+", metavar="DIR_OR_FILES")
    p.add_argument("--model", choices=("ct", "dt"), default="ct")
    p.add_argument("--format", dest="fmt", default="c3x",
                   help="tables number format: c3x, ieee32, float64, qM.N (default c3x)")
    p.add_argument("--out", required=True, type=Path, metavar="TABLES")
    p.add_argument("--report", type=Path, metavar="DIR", help="write reports and plots here")
    p.add_argument("--restart", type=int, default=None, help="only recordings of this restart")
    p.add_argument("--window", type=int, default=240, help="decision window, samples (240)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=10)
    p.set_defaults(run=run)


def run(args) -> int:
    recs = read_recordings(args.inputs, restart=args.restart)
    cfg = default_config(args.model, window=args.window, fs=recs[0].fs)
    with progress(total=2, desc="train") as bar:
        trained = train(recs, cfg, seed=args.seed, epochs=args.epochs)
        bar.update(); bar.set_description("export")
        image = export(trained, args.fmt)
        bar.update()
    write_image(args.out, image)
    rep = trained.report
    print(f"trained on {len(recs)} recordings, {len(trained.features.x)} windows of "
          f"{cfg.window} samples, classes: {', '.join(trained.labels)}")
    for w in trained.windows:
        print(f"  {w.windows:4d} windows from {w.recording} ({w.condition})")
    print(f"DI selected {len(trained.selection.names)} of {len(trained.features.names)} features: "
          + ", ".join(trained.selection.names))
    print(f"SONFIN: {trained.network.n_rules} rules, training accuracy {rep.accuracy[-1]:.1%}, "
          f"{rep.elapsed_s:.1f} s")
    print(f"wrote {args.out} ({len(image)} bytes, {args.fmt})")
    if args.report:
        _report(args.report, trained, recs, args)
    return 0


def _report(folder: Path, trained, recs, args) -> None:
    from host import plots       # matplotlib: only when plots are drawn
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "di.txt").write_text(render_di_table(trained.di) + "\n", encoding="utf-8")
    (folder / "training.txt").write_text(render_training_report(trained.report) + "\n",
                                         encoding="utf-8")
    feats = trained.features
    samples = {c: feats.x[feats.labels == c] for c in trained.labels}
    plots.di_densities(samples, feats.names, trained.selection.names, folder / "di.png")
    written = ["di.txt", "training.txt", "di.png", "heldout.txt"]
    (folder / "confusion_training.png").unlink(missing_ok=True)   # the old, training-set plot
    folds = len(heldout_split(recs).folds)
    try:
        with progress(total=folds, desc="held-out folds", unit="fold") as bar:
            held = heldout(recs, trained.config, number_format=args.fmt, seed=args.seed,
                           epochs=args.epochs, progress=bar.update)
    except (ValueError, TrainingError) as exc:
        text = f"held-out accuracy: not computed ({exc})"
        print(text)
        (folder / "confusion_heldout.png").unlink(missing_ok=True)  # not this run's
    else:
        summary, per_recording = _heldout_text(held, recs, args.fmt)
        print(summary)
        text = summary + "\n" + per_recording
        plots.confusion_heatmap(percent_table(held.confusion), held.labels,
                                folder / "confusion_heldout.png",
                                title="Held-out decision windows recalled (%)")
        written.append("confusion_heldout.png")
    (folder / "heldout.txt").write_text(text + "\n", encoding="utf-8")
    print(f"reports in {folder}/ ({', '.join(written)})")


def _heldout_text(held, recs, fmt: str) -> tuple[str, str]:
    """(method, accuracy and the labelled confusion matrix; the accuracy of each held-out
    recording -- in heldout.txt only)."""
    n = held.confusion.sum()
    lines = [f"held-out method: {held.method}; {held.folds} training runs, tables in {fmt}, "
             "recalled in float64",
             f"held-out accuracy: {held.accuracy:.1%} ({int(np.trace(held.confusion))} of {n} "
             "decision windows)",
             confusion_text(held.labels, percent_table(held.confusion),
                            title="held-out confusion (% of each true condition's windows)")]
    rows = ["per held-out recording:"]
    for i in dict.fromkeys(held.recording.tolist()):
        mine = held.recording == i
        right = int(np.sum(held.true[mine] == held.predicted[mine]))
        rows.append(f"  {recording_name(recs[i], i)}: {right} of {int(mine.sum())} windows")
    return "\n".join(lines), "\n".join(rows)
