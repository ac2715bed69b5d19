"""An accuracy floor on the rotor kit's paper protocol, CT and DT (issue 16 item 5).

host.cli.cmd_paper.run_protocol, what ``rotorfdi paper --model M --seed 1 --restarts 1 --json``
runs: host.paper.protocol_recordings("rotor-kit", seed=1, restarts=1), paper_config(M), SONFIN
trained with seed 1, the float64 recall on float64-exported tables and the c3x recall on c3x
tables over 6 conditions x 1 restart x 10 sets = 60 sets (one set is 1.7 points).

Floors: 5 points under the float64 accuracy measured on 2026-12-17 at commit c619826 -- CT
100.0 % (floor 95.0 %), DT 96.7 % (floor 91.7 %): a drop of three sets or more is a
regression to look at, not noise (the protocol is deterministic for a seed).  The accuracy is
recounted from the true and predicted labels (an undecided window is not correct).  The c3x
decisions equal the float64 ones on every set (agreement 1.0: the largest disagreement rate
over the paper protocol's 1 100 sets is 0, tests/test_firmware_agreement.py).  And the two
float64 recalls, on float64 and on c3x-rounded tables, score differently: the float64 result
really is computed from the float64 tables.
"""

import numpy as np
import pytest

from host.cli.cmd_paper import run_protocol

FLOOR = {"ct": 0.950, "dt": 0.917}      # measured 100.0 % and 96.7 %, minus 5 points


@pytest.mark.parametrize("model", sorted(FLOOR))
def test_kit_accuracy_floor_and_c3x_agreement(model):
    res = run_protocol("rotor-kit", model, 1, restarts=1, quiet=True)
    ev, evc = res["float64"], res["c3x"]
    assert len(ev.true) == len(evc.true) == 60
    accuracy = float(np.mean(ev.predicted == ev.true))
    print(f"rotor-kit {model}: float64 accuracy {accuracy:.1%} (floor {FLOOR[model]:.1%}), "
          f"c3x agreement {np.mean(evc.predicted == ev.predicted):.1%}")
    assert accuracy == pytest.approx(ev.accuracy, abs=1e-12)
    assert accuracy >= FLOOR[model]
    assert np.array_equal(evc.predicted, ev.predicted)
    assert res["tables_float64"].number_format == "float64"
    assert res["tables"].number_format == "c3x"
    assert np.max(np.abs(ev.scores - res["float64_c3x_tables"].scores)) > 0
