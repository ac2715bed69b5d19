"""The firmware benchmark's highest sustained rate is a claim that can fail (benchmarks.firmware
.rate_claim): computed from the worst period on the calibration records, verified by replaying
other records at that rate.  Oracle: the timer budget (2 x the period register, docs/reference/
c3x.md §7.6) against the worst period each record set gives alone."""

import pytest

from benchmarks.firmware import CONDITIONS, highest_rate, rate_claim
from firmware_model.loader import load_tables
from firmware_model.target import Target, TargetConfig
from host.features import SETTLE_S, default_config
from host.sim import simulate
from host.train import export, train


@pytest.fixture(scope="module")
def tables():
    recs = [simulate("rotor-kit", c, seconds=3.0, seed=8) for c in CONDITIONS[:2]]
    return load_tables(export(train(recs, default_config("ct", window=100), seed=0, epochs=1),
                              "c3x"))


def _worst(tables, recs):
    target = Target(TargetConfig(fmt="c3x", settle_s=SETTLE_S, engine="interp"))
    target.boot(tables)
    return target.run(recs).isr.max


def test_a_claim_from_records_without_a_window_end_fails_verification(tables):
    """Calibration records that end before the first window end (no SONFIN recall) give a
    rate the verification records (window ends) overrun: the claim says so and is lowered to
    the rate their own worst period allows, where they hold."""
    short = [simulate("rotor-kit", "normal", seconds=SETTLE_S + 0.3, seed=5, restart=1)]
    long = [simulate("rotor-kit", "imbalance", seconds=SETTLE_S + 1.2, seed=6, restart=2)]
    cal, ver = _worst(tables, short), _worst(tables, long)
    assert ver > cal + 1000                  # a window end costs thousands of cycles
    claim = rate_claim(tables, short, long, engine="interp")
    assert claim["calibration_worst_cycles"] == cal
    assert claim["claimed_rate_hz"] == highest_rate(cal)
    assert not claim["verified"] and claim["verification"]["overruns"] >= 2   # two window ends
    assert claim["verification"]["margin_cycles"] < 0
    assert claim["rate_hz"] == highest_rate(ver) < claim["claimed_rate_hz"]
    assert claim["lowered"]["overruns"] == 0


def test_a_claim_that_holds_reports_its_margin(tables):
    recs = [simulate("rotor-kit", "imbalance", seconds=SETTLE_S + 1.2, seed=6, restart=2)]
    fresh = [simulate("rotor-kit", "normal", seconds=SETTLE_S + 1.2, seed=7, restart=1)]
    claim = rate_claim(tables, recs, fresh, engine="interp")
    v = claim["verification"]
    assert claim["verified"] and v["overruns"] == 0 and "lowered" not in claim
    assert v["margin_cycles"] == v["budget_cycles"] - _worst(tables, fresh) >= 0
    assert claim["replay_above"]["overruns"] > 0     # 5 % above, the budget binds
