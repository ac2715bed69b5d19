"""``rotorfdi run``: the firmware model (TMS320C32) on recordings.

    rotorfdi run --tables TABLES RECORDING... [--format F] [--clock 40|50|60] [--wait-states N]
                 [--rate HZ] [--out LOG.jsonl] [--json] [--check] [--plot DIR]

Boots the firmware with the tables (a bad image: one line naming the field, exit 1), replays
the recordings (equal lengths as one batch of streams) and prints, recording after recording,
each window's diagnosis -- class, margin (best score minus the second), the scores named by
class -- and the recording's verdict line (host.report.verdict_text: the majority class and its
share of the decided windows, the other classes' counts, undecided windows, alarms and the first
alarm's time); then the summary: cycles per kernel, worst sample period against the budget,
overruns, memory per region, events (each explained, :data:`EVENTS`), undecided windows.
``--plot DIR`` writes one timeline PNG per recording (host.timeline: class, scores, alarm,
keyphasor speed against time; ``rotorfdi report LOG.jsonl --plot DIR`` draws the same from a
log).

JSON (``--json`` ``decisions`` and each ``--out`` log line): ``scores`` is the list in the
order of ``classes`` (top level of the summary, and in each log line), ``margin`` best minus
second score (null when undecided), ``rpm`` the mean keyphasor speed over the window from the
recording's pulse times (null with fewer than two pulses in it); the summary adds
``verdicts`` {recording: host.report.Verdict.as_dict} and with ``--plot`` ``plots``, the
files written.  ``decisions`` are grouped by recording, in the order given.  A window whose
inputs cannot carry a diagnosis (firmware_model.undecided: no valid shaft angle for features
that need it, a probe clipped for most of the window or flat) is ``undecided (REASON)``: class
"undecided" and a "reason" in the JSON records and the log, never a class computed from zeros.
``--out`` streams the diagnosis log as JSON lines, flushed per window, into ``LOG.jsonl.part``,
renamed to LOG.jsonl when the run is whole (an interrupted run keeps the part file; SIGINT or
SIGTERM stops the run, reports how many samples and windows it got through, exits 130 / 143).
``--check`` also runs the float64 firmware and reports the fraction of windows with the same
decision, listing each disagreement with its float64 score margin.
Tables with per-variable formats (``rotorfdi train --format fixed32``): the run above is the
per-variable firmware (every named word in its own format); ``per_variable`` adds its overflow
events per variable and in the working format's own ops, and with ``--check`` (from
host.ranges' replays, which keep every named word's values) the share of decisions equal to
float64 and the SQNR (dB, None: identical) of every window-end feature word against float64.
``--json`` prints one JSON object on stdout; progress goes to stderr.

Degraded inputs are flagged in ``input_flags`` (docs/reliability.md): a recording whose header
declares ADC samples clipped at acquisition, a keyphasor with fewer than three pulses (speed and
angle never valid: every window whose features need them is undecided), and each keyphasor gap
longer than 1.5 revolutions (the firmware's dropout rule) with the decision windows it overlaps.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np

from firmware_model.engines import ENGINES
from firmware_model.lower_bound import table_bounds
from firmware_model.memmap import POLICIES
from firmware_model.undecided import UNDECIDED
from host.cli.progress import progress
from host.recording import read_recording
from host.replay import Log, Windows, flag_line, input_flags

__all__ = ["add_parser", "add_target_options", "option_error", "target_config", "run", "summary",
           "EVENTS"]

EVENTS = {
    "overflow": "results beyond the format's range, saturated (c3x beyond ±2^128, fixed point "
                "beyond its Q range): a value the format cannot hold",
    "underflow": "c3x results below 2^-127 ≈ 5.9e-39 in magnitude flushed to zero as the chip "
                 "does (UF flag; counted per result): harmless at these magnitudes",
    "keyphasor_invalid_samples": "samples before the keyphasor's third pulse (start-up: no shaft "
                                 "angle yet)",
    "keyphasor_lost_samples": "samples with no pulse for 1.5 revolutions",
    "keyphasor_dropouts": "times the keyphasor was lost",
    "keyphasor_glitches": "spurious photo-switch edges ignored",
    "keyphasor_pulses_dropped": "pulses latched after the last sample",
    "keyphasor_pulses_overwritten": "pulses replaced by a later one in the same sample interval",
    "adc_clipped": "ADC samples at a rail",
    "rls_covariance_resets": "RLS covariance reset to p0 I (lost definiteness or wind-up)",
    "rls_bad_denominators": "RLS updates with a denominator <= 0 (theta kept)",
    "hostlink_dropped": "records lost to a full host-link FIFO",
}
"""What each counted event means (the text after ``events:``), docs/user-guide.md section 4."""


def add_parser(sub) -> None:
    """Add the ``run`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("run", help="run the firmware model on recordings", description=__doc__)
    p.add_argument("recordings", nargs="+", type=Path, metavar="RECORDING")
    p.add_argument("--tables", required=True, type=Path, metavar="TABLES")
    add_target_options(p)
    p.add_argument("--out", type=Path, metavar="LOG.jsonl", help="diagnosis log (JSON lines)")
    p.add_argument("--json", action="store_true", help="one JSON summary object on stdout")
    p.add_argument("--check", action="store_true", help="compare with the float64 firmware")
    p.add_argument("--plot", type=Path, metavar="DIR",
                   help="write one timeline PNG per recording here")
    p.set_defaults(run=run)


def add_target_options(p) -> None:
    """The card's options (format, clock, wait states, rate, settle, placement, engine)."""
    p.add_argument("--format", dest="fmt", default=None, metavar="F",
                   help="number format: c3x, ieee32, float64, qM.N (default: the tables')")
    p.add_argument("--clock", type=int, choices=(40, 50, 60), default=60,
                   help="C32 grade, MHz CLKIN (default 60)")
    p.add_argument("--wait-states", type=int, default=0, metavar="N",
                   help="external data SRAM (STRB0) wait states 0..7 (default 0)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="timer-0 sample rate (default: the tables' design rate)")
    p.add_argument("--settle", type=float, default=2.0, metavar="S",
                   help="seconds before the first decision window (default 2)")
    p.add_argument("--placement", choices=POLICIES, default="onchip",
                   help="linker policy for the firmware arrays (default onchip)")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="how the firmware model executes: compiled tapes as machine code "
                        "(codegen) or interpreted (interp), or the sample-by-sample counting "
                        "path; auto picks (default; all give the same words and cycles); iss "
                        "runs them as C3x programs on the instruction-set simulator (c3x: the "
                        "same words, and the ISS's cycles beside the modelled ones); rotorfdi "
                        "run also takes each recording through the interrupt-driven firmware "
                        "image and checks its host-link records against the model's")


def option_error(args) -> str | None:
    """What is wrong with the card's options, or None."""
    if not 0 <= args.wait_states <= 7 or (args.rate is not None and not args.rate > 0) \
            or not args.settle >= 0:
        return "--wait-states must be 0..7, --rate > 0, --settle >= 0"
    return None


def target_config(args):
    """The firmware_model TargetConfig of the card's options."""
    from firmware_model.target import TargetConfig  # numba: only when a run runs
    return TargetConfig(clock=args.clock, wait_states=args.wait_states, rate=args.rate,
                        fmt=args.fmt, placement=args.placement, settle_s=args.settle,
                        engine=args.engine)


def run(args) -> int:
    """Boot, replay, report; 1 on a refused image, 2 on unusable options."""
    wrong = option_error(args)
    if wrong:
        print(f"rotorfdi run: error: {wrong}", file=sys.stderr)
        return 2
    from firmware_model.target import Target
    config = target_config(args)
    target = Target(config)
    status = target.boot(args.tables.read_bytes(), path=str(args.tables))
    if not status.loaded:
        print(f"rotorfdi run: error: {status.reason}", file=sys.stderr)
        return 1
    recs = [read_recording(p) for p in args.recordings]
    names = [str(p) for p in args.recordings]
    for rec, name in zip(recs, names):
        rec.metadata.setdefault("path", name)       # errors from the target name the file
    windows = Windows(recs, names, status.tables.network.labels, status.tables.config.window)
    trace = _replay(target, recs, names, args, windows)
    if isinstance(trace, int):
        return trace
    out = summary(trace, windows, bounds=table_bounds(
        status.tables, frontend=config.frontend, iostrb_wait=config.iostrb_wait_states,
        placements=trace.placements, regions=target.regions))
    out["input_flags"] = [f for rec, name in zip(recs, names)
                          for f in input_flags(rec, name, status.tables.config, args.settle)]
    if abs(trace.timer.rate_requested - recs[0].fs) > 1e-9 * recs[0].fs:
        out["input_flags"].append({
            "recording": "*", "flag": "timing_study",
            "detail": f"timer at {trace.timer.rate_requested:.9g} Hz replays the "
                      f"{recs[0].fs:.9g} Hz samples faster or slower: cycles and overruns are "
                      "the rate's, the diagnoses are not meaningful"})
    if args.check:
        ref = Target(replace(config, fmt="float64"))
        ref.boot(status.tables)
        out.update(_agreement(trace, ref.run(recs, names=names)))
    if status.tables.var_formats:
        out["per_variable"] = per_variable(status.tables, recs, trace, check=args.check)
    if args.plot:
        from host.timeline import timelines
        out["plots"] = [str(p) for p in timelines(args.plot, out["decisions"], out["classes"])]
    if args.json:
        print(json.dumps(out))
    else:
        _print_text(out)
    return 0


class _Stopped(KeyboardInterrupt):
    """SIGTERM, raised where the run is, so the log is closed as on Ctrl-C."""


def _on_sigterm(signum, frame):
    raise _Stopped()


def _replay(target, recs, names, args, windows):
    """The trace, or the exit code (130 SIGINT, 143 SIGTERM) of an interrupted run."""
    steps = sum({len(r.y1) for r in recs})
    log = Log(args.out, windows) if args.out else None
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main else None
    try:
        with progress(total=steps, desc=f"run {target.config.fmt or 'tables format'}",
                      unit="sample") as bar:
            got = _Progress(bar, log)
            try:
                trace = target.run(recs, names=names, progress=got.step, on_record=got.record)
            except BaseException as exc:
                if log is not None:
                    log.close(whole=False)
                if not isinstance(exc, KeyboardInterrupt):
                    raise
                kept = f", kept in {log.part}" if log is not None else ""
                sig = "SIGTERM" if isinstance(exc, _Stopped) else "SIGINT"
                print(f"rotorfdi run: interrupted ({sig}) after {got.periods} of {steps} sample "
                      f"periods, {got.windows} windows{kept}", file=sys.stderr)
                return 143 if isinstance(exc, _Stopped) else 130
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)
    if log is not None:
        log.close(whole=True)
    return trace


class _Progress:
    """How far a run got: sample periods done, windows delivered (logged first, if logging)."""

    def __init__(self, bar, log) -> None:
        self.bar, self.log, self.periods, self.windows = bar, log, 0, 0

    def step(self, n: int) -> None:
        self.periods += n
        self.bar.update(n)

    def record(self, rec) -> None:
        if self.log is not None:
            self.log.write(rec)
        self.windows += 1


def summary(trace, windows: Windows, bounds=None) -> dict:
    """The run's summary as a JSON-ready dict (the ``--json`` object).

    ``bounds`` (firmware_model.lower_bound.table_bounds of the tables) adds each kernel's
    hand-counted ``lower_bound`` (cycles per call) beside its modelled cycles.
    """
    from host.report import verdicts

    bounds = bounds or {}
    isr, mem = trace.isr, trace.memory
    decisions = [windows.record(r)
                 for r in sorted(trace.windows, key=lambda r: (r.stream, r.window))]
    alarms = {name: False for name in trace.streams}
    undecided = {name: 0 for name in trace.streams}
    counted = {name: 0 for name in trace.streams}
    for r in trace.windows:
        alarms[trace.streams[r.stream]] |= r.alarm
        undecided[trace.streams[r.stream]] += r.decision == UNDECIDED
        counted[trace.streams[r.stream]] += 1
    out = {
        "format": trace.fmt, "model": trace.model, "clock": trace.timer.clock,
        "rate_hz": trace.timer.rate_requested, "rate_achieved_hz": trace.timer.rate_achieved,
        "timer_period": trace.timer.period, "windows": len(trace.windows),
        "classes": windows.classes, "decisions": decisions,
        "verdicts": {k: v.as_dict() for k, v in verdicts(decisions, windows.classes).items()},
        "alarms": alarms,
        "undecided": {"windows": sum(undecided.values()), "per_recording": undecided,
                      "windows_per_recording": counted},
        "cycles": {"kind": "modelled", "isr_worst": isr.max, "isr_mean": isr.mean,
                   "isr_min": isr.min, "budget": isr.budget, "load_percent": isr.load_percent,
                   "worst_percent": isr.worst_percent,
                   "per_kernel": {k: _kernel(s, bounds.get(k))
                                  for k, s in trace.kernels.items()}},
        "overruns": isr.overruns,
        "memory": {"ram0_words": mem.get("RAM0", 0), "ram1_words": mem.get("RAM1", 0),
                   "external_words": mem.get("STRB0", 0),
                   "placements": {p.name: p.region for p in trace.placements}},
        "events": trace.events,
    }
    if trace.iss is not None:
        iss = trace.iss
        out["cycles_iss"] = {
            "kind": "counted by the instruction-set simulator (the tapes' code; the rest of the "
                    "period as modelled)",
            "isr_worst": iss.max, "isr_mean": iss.mean, "isr_min": iss.min,
            "load_percent": iss.load_percent, "worst_percent": iss.worst_percent,
            "overruns": iss.overruns,
            "per_kernel": {k: {"runs": runs, "mean": per}
                           for k, (runs, per) in trace.iss_kernels.items()}}
        split = trace.iss_split
        out["cycles_iss"]["window_end_in_background"] = {
            "isr_worst": split.isr.max, "isr_mean": split.isr.mean,
            "isr_worst_percent": split.isr.worst_percent, "isr_overruns": split.isr.overruns,
            "background_worst": split.background_max, "background_mean": split.background_mean,
            "windows": split.windows, "background_floor_per_window": split.background_floor,
            "background_fits": split.background_fits}
        im = trace.iss_image
        if im is not None:
            budget = trace.timer.budget_cycles
            out["cycles_iss"]["image"] = {
                "kind": "the interrupt-driven image (ADC codes and photo-switch edges in, "
                        "host-link records out)",
                "streams": im.streams, "records": im.windows,
                "records_equal": im.equal, "records_equal_given_latches": im.equal_given_latches,
                "pulses": im.pulses, "latches_differ": im.latches_differ,
                "isr_worst": im.isr_max, "isr_worst_percent": 100.0 * im.isr_max / budget,
                "isr_mean": im.isr_total / max(im.samples, 1),
                "background_worst": im.background_max, "tint0_missed": im.missed,
                "photo_isr_mean": im.photo_cycles / max(im.photo_calls, 1)}
    return out


def _kernel(stats, bound) -> dict:
    out = {"calls": stats.calls, "min": stats.min, "mean": stats.mean, "max": stats.max}
    if bound is not None:
        out["lower_bound"] = bound.cycles
    return out


def per_variable(tables, recs, trace, *, check: bool) -> dict:
    """Tables with per-variable formats: the run's saturations per variable and in the
    working format's own ops (``trace``: the target ran the per-variable firmware) and, with
    ``check``, the share of window decisions equal to the float64 firmware's and each feature
    word's SQNR (dB; None: identical), from host.ranges' replays (the card's default settings),
    which keep every named word's values."""
    from firmware_model.tables import fixed_words
    working = fixed_words(tables.number_format)
    named = dict(sorted(trace.var_overflows.items()))
    out = {"working_format": str(working), "variables": len(tables.var_formats),
           "normalised": [f.name for f in tables.var_formats if f.normalised],
           "overflow_events": named, "overflow_total": sum(named.values()),
           "working_format_overflows": trace.events.get("overflow", 0) - sum(named.values())}
    if check:
        from host.ranges import FEATURE_PREFIXES, replay_fixed, replay_float64, sqnr_db
        fixed = replay_fixed(recs, tables, working, tables.formats())
        ref = replay_float64(recs, tables)
        same = sum(int(np.sum(a == b)) for a, b in zip(fixed.decisions, ref.decisions))
        n = sum(len(d) for d in ref.decisions)
        feats = [k for k in ref.values if k.startswith(FEATURE_PREFIXES)]
        out["agreement_with_float64"] = same / n if n else 1.0
        out["feature_sqnr_db"] = {k: None if v is None else round(v, 2) if np.isfinite(v)
                                  else "-inf" for k, v in
                                  sqnr_db(ref.values, fixed.values, feats).items()}
    return out


def _agreement(trace, ref) -> dict:
    key = lambda r: (r.stream, r.window)    # noqa: E731
    want = {key(r): r for r in ref.windows}
    diffs = []
    for r in trace.windows:
        f = want[key(r)]
        if r.decision != f.decision:
            decided = UNDECIDED not in (r.decision, f.decision)
            margin = float(max(f.scores) - f.scores[r.decision]) if decided else None
            diffs.append({"recording": trace.streams[r.stream], "window": r.window,
                          "t": round(r.t, 9), "class": r.label, "float64_class": f.label,
                          "float64_margin": margin})
    n = len(trace.windows)
    return {"agreement_with_float64": 1.0 - len(diffs) / n if n else 1.0,
            "disagreements": diffs}


def _window_text(d: dict, classes) -> str:
    """One window: recording, time, class (or undecided and why), margin, the scores by class,
    alarm."""
    flag = "  ALARM" if d["alarm"] else ""
    head = f"{d['recording']}  window {d['window']:4d}  t={d['t']:9.3f} s  "
    if d["margin"] is None:
        why = f" ({d['reason']})" if d.get("reason") else ""
        return f"{head}{d['class']}{why}{flag}"
    scores = " ".join(f"{c} {v:.3f}" for c, v in zip(classes, d["scores"]))
    return f"{head}{d['class']:<15s} margin {d['margin']:.3f}   scores: {scores}{flag}"


def _print_per_variable(pv: dict) -> None:
    print(f"per-variable formats ({pv['variables']} variables, registers "
          f"{pv['working_format']}; {len(pv['normalised'])} normalised), this "
          f"run: {pv['overflow_total']} overflow events at the variables' stores, "
          f"{pv['working_format_overflows']} in the working format's ops"
          + "".join(f"\n  {k} {v}" for k, v in pv["overflow_events"].items()))
    if "agreement_with_float64" in pv:
        sq = {k: v for k, v in pv["feature_sqnr_db"].items() if v is not None}
        worst = min(sq.items(), key=lambda kv: float(kv[1])) if sq else None
        print(f"  decisions equal to float64: {pv['agreement_with_float64']:.4f}; feature "
              f"SQNR worst {worst[0]} {worst[1]} dB" if worst else "  feature SQNR: exact")


def _print_iss(iss: dict, modelled: dict) -> None:
    """The iss engine's counts beside the modelled ones."""
    print(f"sample period (ISS): worst {iss['isr_worst']} / budget {modelled['budget']} cycles "
          f"({iss['worst_percent']:.2f} %), mean load {iss['load_percent']:.2f} %, "
          f"overruns {iss['overruns']}")
    bg = iss["window_end_in_background"]
    print(f"  with the window end in a background loop: sample ISR worst {bg['isr_worst']} "
          f"({bg['isr_worst_percent']:.2f} %), overruns {bg['isr_overruns']}; window end worst "
          f"{bg['background_worst']} cycles of at least {bg['background_floor_per_window']} "
          f"free per window ({'fits' if bg['background_fits'] else 'does NOT fit'})")
    im = iss.get("image")
    if im is not None:
        same = "equal" if im["records_equal"] else (
            "equal given the chip's latches" if im["records_equal_given_latches"] else "DIFFER")
        print(f"  the interrupt-driven image: {im['records']} host-link records {same} "
              f"({im['latches_differ']} of {im['pulses']} pulses latched otherwise than the "
              f"model's); sample ISR worst {im['isr_worst']} ({im['isr_worst_percent']:.3f} %), "
              f"mean {im['isr_mean']:.0f}; window end worst {im['background_worst']}; "
              f"TINT0s missed {im['tint0_missed']}; photo-switch ISR "
              f"{im['photo_isr_mean']:.1f} cycles a call")
    print("ISS cycles per run beside the modelled mean (ISS / modelled):")
    for k, s in iss["per_kernel"].items():
        m = modelled["per_kernel"].get(k)
        beside = f"   modelled {m['mean']:10.1f} ({s['mean'] / m['mean']:4.2f}x)" if m else ""
        print(f"  {k:14s} {s['mean']:10.1f}   x{s['runs']:<8d}{beside}")


def _print_text(out: dict) -> None:
    from host.report import verdict_text, verdicts

    by = {}
    for d in out["decisions"]:
        by.setdefault(d["recording"], []).append(d)
    for name, v in verdicts(out["decisions"], out["classes"]).items():
        for d in by[name]:
            print(_window_text(d, out["classes"]))
        print(verdict_text(v) + "\n")
    c = out["cycles"]
    print(f"\n{out['windows']} windows, format {out['format']}, model {out['model']}, "
          f"C32-{out['clock']}, {out['rate_hz']:g} Hz (achieved {out['rate_achieved_hz']:.6g} Hz,"
          f" period {out['timer_period']})")
    print(f"sample period (modelled): worst {c['isr_worst']} / budget {c['budget']} cycles "
          f"({c['worst_percent']:.2f} %), mean load {c['load_percent']:.2f} %, "
          f"overruns {out['overruns']}")
    print("modelled cycles per call (min / mean / max; hand-counted lower bound, mean / bound):")
    for k, s in c["per_kernel"].items():
        bound = s.get("lower_bound")
        beside = (f"   bound {bound:6d} ({s['mean'] / bound:4.2f}x)" if bound else "")
        print(f"  {k:14s} {s['min']:7d} {s['mean']:10.1f} {s['max']:7d}   x{s['calls']:<8d}"
              f"{beside}")
    if "cycles_iss" in out:
        _print_iss(out["cycles_iss"], c)
    m = out["memory"]
    print(f"memory words: RAM0 {m['ram0_words']}/256, RAM1 {m['ram1_words']}/256, "
          f"external {m['external_words']}")
    for f in out.get("input_flags", []):
        print(flag_line(f))
    events = {k: v for k, v in sorted(out["events"].items()) if v}
    print("events: " + ("" if events else "none"))
    for k, v in events.items():
        print(f"  {k} {v}: {EVENTS.get(k, 'counted by the firmware model')}")
    if "agreement_with_float64" in out:
        print(f"agreement with float64: {out['agreement_with_float64']:.4f} "
              f"({len(out['disagreements'])} disagreements)")
        for d in out["disagreements"]:
            margin = "" if d["float64_margin"] is None else \
                f" (float64 margin {d['float64_margin']:.3g})"
            print(f"  {d['recording']} window {d['window']}: {d['class']} vs float64 "
                  f"{d['float64_class']}{margin}")
    if "per_variable" in out:
        _print_per_variable(out["per_variable"])
    und = out["undecided"]
    print("undecided windows: " + (", ".join(
        f"{k} {v} of {und['windows_per_recording'][k]}"
        for k, v in und["per_recording"].items() if v) or "none"))
    alarms = [k for k, v in out["alarms"].items() if v]
    print("alarm latched: " + (", ".join(alarms) if alarms else "none"))
    if out.get("plots"):
        print(f"timelines: {', '.join(out['plots'])}")
