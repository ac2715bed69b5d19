"""`rotorfdi bench firmware`: the firmware model's speed against real time, per number format.

Replays simulated rotor-kit records through the TMS320C32 model (c3x tables from a quick
training), all measured in one run:

* real-time factor (signal seconds per wall second) of the c3x and float64 firmware on one
  stream and on a batch of six, compiled tapes as machine code (the first run compiles them:
  it is the warm-up, not timed), and ``ratio`` = c3x / float64 on one stream;
* the counting engine (sample by sample through the counting arithmetic) on a short record,
  for the speed-up of the compiled ISR over it;
* worst-case and mean sample-period cycles and CPU load at 200 Hz on a C32-60;
* the highest sample rate the firmware sustains, as a claim that can fail: computed from the
  worst period on the calibration records (the training records: restart 0 of each condition)
  -- the largest timer-0 rate whose budget holds it -- then VERIFIED by replaying other records
  at that rate (seed 4, restarts 1 and 2 of every condition: records no part of the claim
  saw) and counting overruns; the margin is the verification's worst period against the
  budget at the claimed rate.  If an overrun occurs the claim is lowered to the rate the
  verification's own worst period allows (and replayed there), and the result says so.  A
  replay of the calibration records 5 % above the claim shows the budget binds.
"""

from __future__ import annotations

import time

from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from firmware_model.timer import timer0_setup
from host.features import SETTLE_S
from host.paper import paper_config
from host.sim import simulate
from host.train import export, train

__all__ = ["measure", "main"]

CONDITIONS = ("normal", "imbalance", "misalignment", "looseness", "disturbance", "faulty-bearing")


def _timed(tables, recs, config: TargetConfig) -> tuple:
    target = Target(config)
    target.boot(tables)
    start = time.perf_counter()
    trace = target.run(recs)
    return trace, time.perf_counter() - start


def _row(trace, wall: float, fs: float) -> dict:
    return {"samples_per_s": trace.samples / wall, "realtime_factor": trace.samples / fs / wall,
            "mean_period_cycles": trace.isr.mean, "worst_period_cycles": trace.isr.max,
            "budget_cycles": trace.isr.budget, "load_percent": trace.isr.load_percent,
            "wall_s": wall}


def highest_rate(worst_cycles: int, clock: int = 60) -> float:
    """The largest timer-0 rate whose sample period holds ``worst_cycles`` instruction cycles:
    the budget is 2 x the period register (docs/reference/c3x.md §7.6), so the period is
    ceil(worst / 2)."""
    return timer0_setup(200.0, clock).f_timer / -(-worst_cycles // 2)


def _replay(tables, recs, rate: float | None, engine: str) -> dict:
    """Overruns and the worst period of ``recs`` replayed by the c3x firmware at ``rate``."""
    trace, _ = _timed(tables, recs, TargetConfig(fmt="c3x", settle_s=SETTLE_S, rate=rate,
                                                 engine=engine))
    worst, budget = trace.isr.max, trace.isr.budget
    return {"rate_hz": trace.timer.rate_achieved, "overruns": trace.isr.overruns,
            "worst_period_cycles": worst, "budget_cycles": budget,
            "margin_cycles": budget - worst, "margin_percent": 100.0 * (budget - worst) / budget}


def rate_claim(tables, calibration: list, verification: list, *,
               engine: str = "codegen") -> dict:
    """The highest sustained rate from the worst period on ``calibration``, verified on
    ``verification`` (see the module docstring); ``engine`` runs the c3x firmware."""
    worst = _replay(tables, calibration, None, engine)["worst_period_cycles"]
    claimed = highest_rate(worst)
    check = _replay(tables, verification, claimed, engine)
    out = {"calibration_worst_cycles": worst, "claimed_rate_hz": claimed,
           "verification": check, "verified": check["overruns"] == 0, "rate_hz": claimed,
           "replay_above": _replay(tables, calibration, claimed * 1.05, engine)}
    if not out["verified"]:
        out["rate_hz"] = highest_rate(check["worst_period_cycles"])
        out["lowered"] = _replay(tables, verification, out["rate_hz"], engine)
    return out


def measure(seconds: float = 600.0, model: str = "ct") -> dict:
    """The benchmark object (see the module docstring)."""
    cfg = paper_config(model)
    training = [simulate("rotor-kit", c, seconds=SETTLE_S + 6.0, seed=3) for c in CONDITIONS]
    tables = load_tables(export(train(training, cfg, seed=0, epochs=3), "c3x"))
    recs = [simulate("rotor-kit", c, seconds=seconds, seed=3, restart=1) for c in CONDITIONS]
    short = [simulate("rotor-kit", "imbalance", seconds=SETTLE_S + 3.0, seed=3, restart=1)]
    fs = recs[0].fs
    out: dict = {"model": model, "signal_s": seconds}
    for fmt in ("float64", "c3x"):
        config = TargetConfig(fmt=fmt, settle_s=SETTLE_S, engine="codegen")
        _timed(tables, short, config)                   # warm-up: machine code, caches
        entry = _row(*_timed(tables, recs[:1], config), fs)
        entry["batch6"] = _row(*_timed(tables, recs, config), fs)
        out[fmt] = entry
    out["ratio"] = out["c3x"]["realtime_factor"] / out["float64"]["realtime_factor"]
    counting = _row(*_timed(tables, short, TargetConfig(fmt="c3x", settle_s=SETTLE_S,
                                                        engine="counting")), fs)
    out["counting_c3x"] = counting
    out["compiled_over_counting"] = out["c3x"]["realtime_factor"] / counting["realtime_factor"]
    fresh = [simulate("rotor-kit", c, seconds=60.0, seed=4, restart=r) for r in (1, 2)
             for c in CONDITIONS]
    out["highest_rate"] = rate_claim(tables, training, fresh)
    return out


def main(json: bool = False) -> dict:
    """Run and print (or return the object for --json)."""
    res = measure()
    if not json:
        print(f"{res['signal_s']:.0f} s of signal per stream, CT model, C32-60, compiled tapes "
              "(machine code)")
        print(f"{'format':<8} {'streams':>7} {'samples/s':>12} {'x real time':>12} "
              f"{'mean cycles':>12} {'worst':>7} {'load %':>7}")
        for fmt in ("float64", "c3x"):
            for streams, row in ((1, res[fmt]), (len(CONDITIONS), res[fmt]["batch6"])):
                print(f"{fmt:<8} {streams:>7} {row['samples_per_s']:>12,.0f} "
                      f"{row['realtime_factor']:>12,.1f} {row['mean_period_cycles']:>12,.0f} "
                      f"{row['worst_period_cycles']:>7,} {row['load_percent']:>7.2f}")
        c = res["counting_c3x"]
        print(f"c3x / float64 real-time factor (one stream): {res['ratio']:.3f}")
        print(f"counting engine, c3x: {c['realtime_factor']:.2f} x real time; compiled ISR is "
              f"{res['compiled_over_counting']:,.0f} x faster")
        h, v = res["highest_rate"], res["highest_rate"]["verification"]
        print(f"highest sustained rate claimed: {h['claimed_rate_hz']:,.0f} Hz (worst period "
              f"{h['calibration_worst_cycles']:,} cycles on the training records)")
        print(f"  verified on {len(CONDITIONS) * 2} fresh records (seed 4, restarts 1-2): "
              f"{v['overruns']} overruns, worst period {v['worst_period_cycles']:,} of "
              f"{v['budget_cycles']:,} cycles (margin {v['margin_cycles']:,} cycles, "
              f"{v['margin_percent']:.2f} %)")
        if not h["verified"]:
            print(f"  VERIFICATION FAILED: claim lowered to {h['rate_hz']:,.0f} Hz "
                  f"({h['lowered']['overruns']} overruns there)")
        a = h["replay_above"]
        print(f"  training records at +5 % ({a['rate_hz']:,.0f} Hz): {a['overruns']} overruns")
    return res
