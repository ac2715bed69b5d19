"""`rotorfdi train DIR_OR_FILES --model ct|dt --format F --out TABLES [--report DIR]`.

The training stage on your recordings (one or more per condition, the condition named in each
file's metadata): float64 features through the firmware's own kernels, the DI selection, input
scaling, SONFIN structure and parameter learning, then the network-tables image for the chosen
number format, written whole or not at all.  Every recording gives its condition an equal
share of the 128 training windows per condition (ceil(128 / R) each of R recordings); the
command prints how many windows it took from each.  ``--restart 0`` keeps only restart 0 of a
`rotorfdi simulate --all-conditions` folder (the paper's training stage).

Labels are checked (host.conditions): each recording's ``condition`` must be a known condition,
or a class of your own named with ``--new-condition NAME`` (repeatable); a near-miss such as
'imbalanse' is refused naming the file and the condition meant.  All recordings share one sample
rate (``rotorfdi resample`` converts one).  The decision window is given in seconds
(``--window-s``, default 1.2 s) so it means the same at any rate; ``--window N`` gives it in
samples.

``--format fixed32`` (``fixed24``, ``fixed16``): per-variable fixed point.  The range analysis
(host.ranges) runs the float64 firmware of the trained network over the training recordings,
proposes each stored variable's Q format at that word length with ``--guard`` guard bits
(default 3) and exports them (tables ABI: var_names, var_formats) with the registers' 64-bit
working format as the tables' number format.  A variable of one sign whose dynamic range
exceeds word - guard bits (the UD diagonal, M2/n, a reciprocal) gets a normalised word, a
word-bit mantissa with its own exponent (block floating point with a block of one word), and
the command names each with the reason; any other variable whose integer and guard bits do not
fit the word fails the export naming it and its range.

The ADC range follows the sensor (host.acquisition): ``--adc-full-scale-um UM``, else the
sensor chain the recordings name (the simulator's: the card's own +-1270.6 um), else the
smallest 1-2-5 value over twice the training signals' peak (a displacement integrated from an
accelerometer is a few micrometres); the tables carry it, so recall reads through the same ADC.
A probe flat after that ADC in a training window (window std below one step: the firmware
leaves such windows undecided) is refused, naming the recording and probe.  Recordings whose
keyphasor was synthesised from a nominal RPM (``import cwru``) are trained without the features
that carry its phase (host.phase_features: DT's forcing coefficients), and the command says so.

A SONFIN whose accuracy on its own training windows is below 90 % is a failed training: one
line naming the classes it confuses, exit 1, no tables written.

``--report DIR`` adds a held-out accuracy (host.train.heldout): leave one recording out where a
condition has several recordings, the last third of the recording held out where it has one;
each fold retrains everything (features, DI, scaling, SONFIN) without its held-out windows.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from host.acquisition import choose_range
from host.cli.inputs import read_recordings
from host.cli.progress import progress
from host.conditions import check_condition, check_new
from host.di import render_di_table
from host.errors import RecordingError
from host.exporter import export_tables, write_image
from host.features import default_config
from host.ranges import DEFAULT_GUARD, FIXED_FORMATS, check_word
from host.report import confusion_text, percent_table
from host.sonfin.fit import TrainingError, render_training_report
from host.train import (
    export,
    heldout,
    heldout_split,
    recording_name,
    train,
    training_confusion,
)

__all__ = ["add_parser", "run", "ACCURACY_FLOOR"]

ACCURACY_FLOOR = 0.9
"""Training accuracy (on its own training windows) below which a training has failed."""


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train SONFIN on recordings and export network tables",
                       description=__doc__)
    p.add_argument("inputs", nargs="+", metavar="DIR_OR_FILES")
    p.add_argument("--model", choices=("ct", "dt"), default="ct")
    p.add_argument("--format", dest="fmt", default="c3x",
                   help="tables number format: c3x, ieee32, float64, qM.N, or per-variable "
                        "fixed point fixed32, fixed24, fixed16 (default c3x)")
    p.add_argument("--guard", type=int, default=DEFAULT_GUARD, metavar="BITS",
                   help=f"guard bits above each variable's max |x| with fixedNN ({DEFAULT_GUARD})")
    p.add_argument("--out", required=True, type=Path, metavar="TABLES")
    p.add_argument("--report", type=Path, metavar="DIR", help="write reports and plots here")
    p.add_argument("--restart", type=int, default=None, help="only recordings of this restart")
    win = p.add_mutually_exclusive_group()
    win.add_argument("--window-s", type=float, default=1.2, metavar="S",
                     help="decision window, seconds (1.2; a whole number of samples)")
    win.add_argument("--window", type=int, metavar="N", help="decision window, samples")
    p.add_argument("--adc-full-scale-um", type=float, metavar="UM",
                   help="probe displacement at the ADC's full scale (default: from the "
                        "recordings' sensor chain or their peak)")
    p.add_argument("--new-condition", action="append", default=[], metavar="NAME",
                   help="accept NAME, not a known condition, as a class (repeatable)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=10)
    p.set_defaults(run=run)


def run(args) -> int:
    """Train and export; 2 on a bad --window-s / --new-condition, 1 on bad recordings."""
    recs = read_recordings(args.inputs, restart=args.restart)
    try:
        window = _window_samples(args, recs[0].fs)
        check_new(args.new_condition)
        adc = choose_range(recs, args.adc_full_scale_um)
    except ValueError as exc:
        print(f"rotorfdi train: error: {exc}", file=sys.stderr)
        return 2
    word = FIXED_FORMATS.get(args.fmt.strip().lower())
    if word is not None:
        try:
            check_word(word, args.guard)
        except ValueError as exc:
            print(f"rotorfdi train: error: {exc}", file=sys.stderr)
            return 2
    _check_recordings(recs, args.new_condition)
    cfg = default_config(args.model, window=window, fs=recs[0].fs, adc_range_um=adc.range_um)
    with progress(total=2, desc="train") as bar:
        trained = train(recs, cfg, seed=args.seed, epochs=args.epochs)
        own = training_confusion(trained)
        failed = _failure(own, trained.labels)
        if failed:
            print(f"rotorfdi train: error: {failed}", file=sys.stderr)
            return 1
        bar.update(); bar.set_description("export")
        design = None if word is None else _fixed_design(trained, recs, word, args.guard)
        image = export(trained, args.fmt) if design is None else export_tables(
            trained.network, config=trained.config, selection=trained.selection,
            scaling=trained.scaling, number_format=str(design.working).lower(),
            var_formats=design.formats)
        bar.update()
    write_image(args.out, image)
    print(f"trained on {len(recs)} recordings, {len(trained.features.x)} windows of "
          f"{cfg.window} samples, classes: {', '.join(trained.labels)}")
    for w in trained.windows:
        print(f"  {w.windows:4d} windows from {w.recording} ({w.condition})")
    print(adc.text())
    if trained.synthesised:
        print(_synthesised_text(trained))
    print(f"DI selected {len(trained.selection.names)} of {len(trained.features.names)} features: "
          + ", ".join(trained.selection.names))
    print(f"SONFIN: {trained.network.n_rules} rules, training accuracy "
          f"{np.trace(own) / own.sum():.1%} (its own windows, recalled), "
          f"{trained.report.elapsed_s:.1f} s")
    print(f"wrote {args.out} ({len(image)} bytes, {args.fmt})")
    if design is not None:
        print(_design_text(design, word, args.guard))
        args.fmt = str(design.working).lower()        # the held-out tables' format
    if args.report:
        _report(args.report, trained, recs, args)
    return 0


def _failure(confusion: np.ndarray, labels) -> str | None:
    """The one-line reason of a failed training (accuracy below ACCURACY_FLOOR on its own
    training windows: the classes it confuses, most windows first), or None."""
    accuracy = np.trace(confusion) / max(1, confusion.sum())
    if accuracy >= ACCURACY_FLOOR:
        return None
    wrong = sorted(((int(confusion[t, p]), t, p) for t in range(len(labels))
                    for p in range(len(labels)) if t != p and confusion[t, p]), reverse=True)
    said = "; ".join(f"{labels[t]} called {labels[p]} in {n} of {int(confusion[t].sum())}"
                     for n, t, p in wrong[:3])
    return (f"training failed: SONFIN's accuracy on its own training windows is "
            f"{accuracy:.1%}, below {ACCURACY_FLOOR:.0%}: {said}; no tables written")


def _synthesised_text(trained) -> str:
    """What training did about recordings with a synthesised keyphasor."""
    n = len(trained.synthesised)
    head = (f"keyphasor synthesised from the nominal RPM in {n} of {len(trained.windows)} "
            "recordings (its zero is arbitrary): ")
    if not trained.excluded:
        return head + (f"no {trained.config.model.upper()} feature carries its phase "
                       "(host.phase_features), none left out")
    return head + ("trained without the features that carry its phase: "
                   + ", ".join(trained.excluded))


def _fixed_design(trained, recs, word: int, guard: int):
    """Range analysis of the trained network's float64 firmware on the training recordings,
    and the per-variable formats (host.ranges.variable_formats)."""
    from firmware_model.loader import load_tables
    from host.ranges import collect_ranges, variable_formats
    tables = load_tables(export(trained, "float64"), pipeline=True)
    ranges, _ = collect_ranges(recs, tables)
    return variable_formats(ranges, word=word, guard=guard)


def _design_text(design, word: int, guard: int) -> str:
    """What the fixed-point export holds, the normalised variables named with the reason."""
    fixed = len(design.formats) - len(design.normalised)
    lines = [f"per-variable fixed point: {fixed} variables in {word}-bit Q formats with {guard} "
             f"guard bits, registers in the working format {design.working}"
             + (f"; {len(design.zero)} always zero, left in the working format"
                if design.zero else "")]
    if design.normalised:
        lines.append(f"{len(design.normalised)} variables normalised (a {word}-bit mantissa "
                     "with its own exponent), one Q format of the word cannot hold them:")
        lines += [f"  {name}: {what}" for name, what in design.normalised]
    return "\n".join(lines)


def _window_samples(args, fs: float) -> int:
    """The decision window in samples: --window, or --window-s x fs (a whole number)."""
    if args.window is not None:
        n = args.window
    else:
        n = round(args.window_s * fs)
        if abs(args.window_s * fs - n) > 1e-6 * max(1, n):
            raise ValueError(f"--window-s {args.window_s:g} is {args.window_s * fs:g} samples at "
                             f"{fs:g} Hz: not a whole number")
    if n < 2:
        raise ValueError(f"decision window of {n} samples: need at least 2")
    return n


def _check_recordings(recs, new) -> None:
    """Every recording labelled with a known or --new-condition class, all at one rate."""
    fs = recs[0].fs
    for i, rec in enumerate(recs):
        name = recording_name(rec, i)
        if "condition" not in rec.metadata:
            raise RecordingError(name, "no condition label: a training recording names its "
                                       "condition", field="condition")
        try:
            check_condition(rec.metadata["condition"], new=new)
        except ValueError as exc:
            raise RecordingError(name, str(exc), field="condition") from None
        if rec.fs != fs:
            raise RecordingError(name, f"sample rate {rec.fs:g} Hz, the first recording's is "
                                       f"{fs:g} Hz: convert it with rotorfdi resample REC "
                                       f"--fs {fs:g} --out NEW.csv", field="sample_rate_hz")


def _report(folder: Path, trained, recs, args) -> None:
    from host import plots  # matplotlib: only when plots are drawn
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "di.txt").write_text(render_di_table(trained.di) + "\n", encoding="utf-8")
    (folder / "training.txt").write_text(render_training_report(trained.report) + "\n",
                                         encoding="utf-8")
    feats = trained.features
    samples = {c: feats.x[feats.labels == c] for c in trained.labels}
    plots.di_densities(samples, trained.di, folder / "di.png")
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
