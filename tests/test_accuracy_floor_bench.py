"""Accuracy floors on the bench that varies the machine (issue 26 item 5): the rotor kit under
plant variation (Jeffcott physics) and on the ROSS finite-element rotor, CT and DT.

host.cli.cmd_paper.run_protocol, what ``rotorfdi paper --rig rotor-kit --model M --seed 1
--restarts R --variation V --physics P --json`` runs: training on restart 0 of each condition,
recall on restarts 1..R, 10 sets each, float64 tables recalled in float64 and c3x tables through
the c3x firmware arithmetic.  Seed 1 is a design seed.

  plant, Jeffcott: R = 2, 120 sets (one set 0.8 points); every restart is another machine
                   (residual unbalance x U(0.7, 1.3) at any angle, speed, stiffness, damping)
                   and every fault another severity, U(0.5, 1);
  paper, ROSS:     R = 1, 60 sets (1.7 points); the second physics, restarts as the paper's.

Floors: 5 points under the float64 accuracy measured on the commit that set them (in FLOOR's
comments): a drop of four to six sets is a regression to look at, not noise (the protocol is
deterministic for a seed).  The c3x decisions equal the float64 ones on every set.
"""

import numpy as np
import pytest

from host.cli.cmd_paper import run_protocol

BENCH = {   # (variation, physics, model): (restarts, floor); measured 2026-12-24 on 46999cc
    ("plant", "jeffcott", "ct"): (2, 0.925),     # 97.5 %
    ("plant", "jeffcott", "dt"): (2, 0.917),     # 96.7 %
    ("paper", "ross", "ct"): (1, 0.950),         # 100.0 %
    ("paper", "ross", "dt"): (1, 0.950),         # 100.0 %
}


@pytest.mark.parametrize("variation, physics, model", sorted(BENCH))
def test_kit_accuracy_floor_on_the_bench(variation, physics, model):
    if physics == "ross":
        pytest.importorskip("ross", reason="the ROSS physics needs the 'ross' extra")
    restarts, floor = BENCH[variation, physics, model]
    res = run_protocol("rotor-kit", model, 1, restarts=restarts, quiet=True,
                       variation=variation, physics=physics)
    ev, evc = res["float64"], res["c3x"]
    assert len(ev.true) == len(evc.true) == 60 * restarts
    accuracy = float(np.mean(ev.predicted == ev.true))
    print(f"rotor-kit {model} {variation} {physics}: float64 accuracy {accuracy:.1%} "
          f"(floor {floor:.1%}), c3x agreement {np.mean(evc.predicted == ev.predicted):.1%}")
    assert accuracy >= floor
    assert np.array_equal(evc.predicted, ev.predicted)
