"""`rotorfdi bench issmodel [--json]`: the firmware's tapes as C3x programs on the
instruction-set simulator against the c3x model, on the demo's recall records and a second
design seed's, CT and DT, and the ISS's cycles beside the modelled ones.

Per case (seed 1: what `rotorfdi demo` runs -- its training, its tables, its 12 recall records;
seed 2: the paper's protocol with five recall restarts, 30 records), the c3x tables replayed on
the ISS (TargetConfig engine 'iss', firmware_model.iss_engine) and by the tape interpreter:
``equal`` is every window record the same (features, scores, decision: the host-link words;
the cycles are each engine's own and set aside), ``windows`` their number; then the sample
period's worst and mean as the ISS counts the tapes' code and as the schedule models it
(percent of a C32-60's 150 000 cycles at 200 Hz), the ISR's worst with the window end moved to
a background loop and the window end's worst cycles, and per kernel the ISS's cycles per run
against the modelled mean.  Then the interrupt-driven image (firmware_model.asmgen.image) on
each record, given only the ADC codes and the photo switch's edges: its host-link records
against the interpreter's (firmware_model.hostlink.encode_record: header, class word, alarm,
scores, selected features); the pulses whose latch on the chip differs from the model's
constant-latency one (TargetConfig.latency_cycles) -- where any does, the records are compared
once more with the model given the chip's latches; the sample ISR's worst and the window
end's worst as the ISS counts them under timer 0, and TINT0s missed; for seed 1's CT tables the
image once more on the first record with STRB0 at 1 and 2 wait states; the photo-switch
ISR's ISS cycles a call against the model's price (program.PHOTO_ISR).  ``passed`` is every
case equal on the tapes and on the image (given the chip's latches); the command exits 1
otherwise.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

from firmware_model.asmgen.image import check_streams
from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig, TargetRun
from host.features import SETTLE_S
from host.paper import paper_config, protocol_recordings
from host.train import export, train

__all__ = ["measure", "main"]

CASES = ((1, 2), (2, 5))          # (seed, recall restarts): the demo's, then the paper's protocol
WAIT_STATES = (1, 2)              # STRB0 wait states the image also runs at (seed 1, CT)


def _trace(tables, recall, engine: str):
    target = Target(TargetConfig(clock=60, fmt="c3x", settle_s=SETTLE_S, engine=engine))
    target.boot(tables)
    start = time.perf_counter()
    trace = target.run(recall)
    return trace, time.perf_counter() - start


def _image(tables, recall, want, wait_states: int = 0) -> dict:
    """The interrupt-driven image on each recall record, STRB0 at ``wait_states``
    (firmware_model.asmgen.image.check_streams): its records against ``want``'s (the
    interpreter's trace of the same records, at 0 wait states: the words do not depend on
    them)."""
    target = Target(TargetConfig(clock=60, fmt="c3x", settle_s=SETTLE_S,
                                 wait_states=wait_states))
    target.boot(tables)
    run = TargetRun(target, tables.config, recall, tuple(range(len(recall))), None, None)
    start = time.perf_counter()
    got = check_streams(run, recall, [[w for w in want.windows if w.stream == i]
                                      for i in range(len(recall))])
    budget = run.timer.budget_cycles
    return {"equal": got.equal, "equal_given_latches": got.equal_given_latches,
            "pulses": got.pulses, "latches_differ": got.latches_differ,
            "isr_worst": got.isr_max, "isr_worst_percent": 100.0 * got.isr_max / budget,
            "background_worst": got.background_max, "missed": got.missed,
            "photo_isr_mean": got.photo_cycles / max(got.photo_calls, 1),
            "photo_isr_modelled": run.firmware(1).photo_isr_cycles(),
            "run_s": time.perf_counter() - start}


def _case(seed: int, restarts: int, model: str, training, recall) -> dict:
    tables = load_tables(export(train(training, paper_config(model), seed=seed), "c3x"))
    want, model_s = _trace(tables, recall, "interp")
    got, iss_s = _trace(tables, recall, "iss")
    image = _image(tables, recall, want)
    slow = {w: _image(tables, recall[:1], want, w) for w in WAIT_STATES} \
        if (seed, model) == (1, "ct") else {}
    uncycled = [[replace(w, cycles=0) for w in t.windows] for t in (got, want)]
    kernels = {k: {"iss": per, "modelled": want.kernels[k].mean, "runs": runs}
               for k, (runs, per) in got.iss_kernels.items() if k in want.kernels}
    return {"seed": seed, "restarts": restarts, "model": model, "records": len(recall),
            "windows": len(got.windows), "equal": uncycled[0] == uncycled[1],
            "iss_worst_percent": got.iss.worst_percent, "iss_mean": got.iss.mean,
            "iss_overruns": got.iss.overruns,
            "modelled_worst_percent": want.isr.worst_percent, "modelled_mean": want.isr.mean,
            "isr_alone_worst_percent": got.iss_split.isr.worst_percent,
            "window_end_worst": got.iss_split.background_max,
            "background_fits": got.iss_split.background_fits,
            "kernels": kernels, "iss_run_s": iss_s, "interp_run_s": model_s, "image": image,
            "image_wait_states": slow}


def measure() -> dict:
    """The benchmark object (see the module docstring)."""
    load = os.getloadavg()[0]
    cases = []
    for seed, restarts in CASES:
        training, recall = protocol_recordings("rotor-kit", seed=seed, restarts=restarts)
        cases += [_case(seed, restarts, m, training, recall) for m in ("ct", "dt")]
    return {"cases": cases, "load_before": load, "load_after": os.getloadavg()[0],
            "passed": all(c["equal"] and c["image"]["equal_given_latches"]
                          and all(w["equal_given_latches"]
                                  for w in c["image_wait_states"].values())
                          for c in cases)}


def main(json: bool = False) -> dict:
    """Run and print (or return the object for --json)."""
    res = measure()
    if not json:
        print("the firmware's tapes on the ISS against the c3x model, rotor kit, C32-60, 200 Hz")
        print(f"{'seed':>4} {'model':<5} {'records':>7} {'windows':>7} {'equal':>6} "
              f"{'ISS worst %':>11} {'modelled worst %':>16} {'ISS mean':>9} {'modelled':>9} "
              f"{'ISR alone %':>11} {'window end':>10} {'ISS run s':>9} {'interp s':>8}")
        for c in res["cases"]:
            print(f"{c['seed']:>4} {c['model']:<5} {c['records']:>7} {c['windows']:>7} "
                  f"{'yes' if c['equal'] else 'NO':>6} {c['iss_worst_percent']:>11.2f} "
                  f"{c['modelled_worst_percent']:>16.2f} {c['iss_mean']:>9.0f} "
                  f"{c['modelled_mean']:>9.0f} {c['isr_alone_worst_percent']:>11.2f} "
                  f"{c['window_end_worst']:>10d} {c['iss_run_s']:>9.1f} {c['interp_run_s']:>8.1f}")
        print("ISR alone: the sample ISR's worst with the window end in a background loop; "
              "window end: its worst cycles")
        for c in res["cases"]:
            print(f"seed {c['seed']} {c['model']}: ISS cycles per run / modelled mean: "
                  + ", ".join(f"{k} {v['iss']:.0f}/{v['modelled']:.0f}"
                              for k, v in c["kernels"].items()))
        print("the interrupt-driven image (ADC and photo switch in, records out), per case: "
              "records equal to the model's, pulses latched otherwise than the model's / "
              "pulses (records equal given the chip's latches), sample ISR worst (ISS, entry "
              "and context included), window end worst, TINT0s missed, the photo-switch ISR's "
              "cycles a call (ISS, entry included) against the model's")
        yes = lambda b: "yes" if b else "NO"            # noqa: E731
        for c in res["cases"]:
            im = c["image"]
            print(f"  seed {c['seed']} {c['model']}: {yes(im['equal'])}, "
                  f"{im['latches_differ']}/{im['pulses']} ({yes(im['equal_given_latches'])}), "
                  f"{im['isr_worst']} cycles ({im['isr_worst_percent']:.3f} %), "
                  f"{im['background_worst']} cycles, {im['missed']} missed, photo ISR "
                  f"{im['photo_isr_mean']:.1f} / modelled {im['photo_isr_modelled']} cycles a "
                  f"call, {im['run_s']:.1f} s")
        for c in res["cases"]:
            for w, im in c["image_wait_states"].items():
                print(f"  seed {c['seed']} {c['model']}, first record, STRB0 at {w} wait "
                      f"state{'s' if w > 1 else ''}: {yes(im['equal'])}, "
                      f"{im['latches_differ']}/{im['pulses']} "
                      f"({yes(im['equal_given_latches'])}), "
                      f"{im['isr_worst']} cycles ({im['isr_worst_percent']:.3f} %), "
                      f"{im['background_worst']} cycles, {im['missed']} missed")
        print(f"load average {res['load_before']:.2f} before, {res['load_after']:.2f} after")
        print("passed" if res["passed"] else "FAILED")
    return res
