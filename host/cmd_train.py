"""`rotorfdi train DIR_OR_FILES --model ct|dt --format F --out TABLES [--report DIR]`.

The training stage on your recordings (one or more per condition, the condition named in each
file's metadata): float64 features through the firmware's own kernels, the DI selection, input
scaling, SONFIN structure and parameter learning, then the network-tables image for the chosen
number format, written whole or not at all.  ``--restart 0`` keeps only restart 0 of a
`rotorfdi simulate --all-conditions` folder (the paper's training stage).
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from firmware_model.loader import load_tables
from host import plots
from host.di import render_di_table
from host.exporter import write_image
from host.evaluate import confusion_matrix, recall_features
from host.features import default_config
from host.inputs import read_recordings
from host.sonfin.train import render_training_report
from host.report import percent_table
from host.train import export, train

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
    with tqdm(total=2, desc="train", file=sys.stderr) as bar:
        trained = train(recs, cfg, seed=args.seed, epochs=args.epochs)
        bar.update(); bar.set_description("export")
        image = export(trained, args.fmt)
        bar.update()
    write_image(args.out, image)
    rep = trained.report
    print(f"trained on {len(recs)} recordings, {len(trained.features.x)} windows of "
          f"{cfg.window} samples, classes: {', '.join(trained.labels)}")
    print(f"DI selected {len(trained.selection.names)} of {len(trained.features.names)} features: "
          + ", ".join(trained.selection.names))
    print(f"SONFIN: {trained.network.n_rules} rules, training accuracy {rep.accuracy[-1]:.1%}, "
          f"{rep.elapsed_s:.1f} s")
    print(f"wrote {args.out} ({len(image)} bytes, {args.fmt})")
    if args.report:
        _report(args.report, trained, load_tables(image))
    return 0


def _report(folder: Path, trained, tables) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "di.txt").write_text(render_di_table(trained.di) + "\n", encoding="utf-8")
    (folder / "training.txt").write_text(render_training_report(trained.report) + "\n",
                                         encoding="utf-8")
    feats = trained.features
    samples = {c: feats.x[feats.labels == c] for c in trained.labels}
    plots.di_densities(samples, feats.names, trained.selection.names, folder / "di.png")
    _, predicted = recall_features(tables, feats)
    conf = confusion_matrix(feats.labels, predicted, trained.labels)
    plots.confusion_heatmap(percent_table(conf), trained.labels, folder / "confusion_training.png",
                            title="Training windows recalled through the exported tables (%)")
    print(f"reports in {folder}/ (di.txt, training.txt, di.png, confusion_training.png)")
