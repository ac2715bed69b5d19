"""The band lane end to end: the window features on simulated recordings, and the per-variable
fixed-point formats of its words on a probe gap of 1000 um.

Feature level: the rig simulator's faulty bearing (outer-race impulses at BPFO, ~76 Hz at the
kit's 1500 rpm, host/sim/faults.py) against normal running, Jeffcott physics, seed 1, 4 s (two
windows after the settling time), features by the firmware model in float64
(host.features.extract, the path training takes).  Measured on this branch (band_rms of the
vertical probe y2, faulty / normal, every window): 1.13 (2.95 against 2.61 um); asserted above
1.06.  The ROSS physics (not on this branch) measured 1.01 from a copy of main's host.sim
(3.11 against 3.07 um): its defect's energy at 200 Hz lies on 3X (BPFO 76 Hz against 75 Hz) and
the pedestal ring (620 Hz) is above the Nyquist limit -- docs/kernels.md "Band lane".

Fixed point: the range analysis (host.ranges, every sample of the run, start-up transient
included) of a recording with a 1000 um gap on both probes gives each band word its Q format;
replayed in those formats (32-bit words, the default guard bits) no band word and no moment
lane saturates, and the biquad's output b needs no more integer bits than its states (which
carry the gap's image g y at rest: the transient b(0) = g y(0) is no larger).
"""

from dataclasses import replace

import numpy as np
import pytest

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.tables import FeatureSelection, InputScaling
from host.exporter import export_tables
from host.features import default_config, extract, feature_names
from host.sim import simulate

MARGIN = 1.06


def test_band_rms_of_the_vertical_probe_rises_with_a_bearing_defect():
    cfg = default_config("ct")
    recs = [simulate("rotor-kit", c, seconds=4, seed=1, physics="jeffcott")
            for c in ("normal", "faulty-bearing")]
    fs = extract(recs, cfg)
    j = fs.names.index("band_rms(y2)")
    normal, faulty = (fs.x[fs.recording == i, j] for i in (0, 1))
    print(f"\nBAND band_rms(y2) normal {normal} faulty {faulty} ratio "
          f"{faulty.min() / normal.max():.3f}")
    assert faulty.min() > MARGIN * normal.max()
    k = fs.names.index("kurt(y2)")
    assert np.all((fs.x[:, k] > 1.0) & (fs.x[:, k] < 10.0))       # tones and noise: no spike


@pytest.fixture(scope="module")
def gap_kit(tmp_path_factory):
    from firmware_model.loader import load_tables
    cfg = default_config(window=32)
    rng = np.random.default_rng(1)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=rng.normal(size=(2, 2, 3)),
                        term_mask=np.ones((2, 2, 2), dtype=bool), labels=("normal", "imbalance"))
    names = feature_names("ct", orders=True, signal=True)
    idx = (names.index("band_rms(y2)"), names.index("kurt(y2)"))
    sel = FeatureSelection(idx, tuple(names[i] for i in idx))
    tables = load_tables(export_tables(net, config=cfg, selection=sel,
                                       scaling=InputScaling(np.ones(2), np.ones(2)),
                                       number_format="float64"))
    rec = simulate("rotor-kit", "faulty-bearing", seconds=2.5, seed=3)
    rec = replace(rec, y1=rec.y1 + 1000.0, y2=rec.y2 + 1000.0)
    return tables, [rec]


def test_band_words_take_a_1000_um_gap_without_saturating(gap_kit):
    from host.ranges import collect_ranges, record, replay_fixed, variable_formats
    tables, recs = gap_kit
    ranges, unnamed = collect_ranges(recs, tables)
    assert unnamed == 0
    band = {n: r for n, r in ranges.items() if n.startswith("band.")}
    assert len(band) == 6 + 8, sorted(band)
    states = max(band[f"band.y{i}.z{j}"].max_abs for i in (1, 2) for j in (1, 2))
    print("\nBANDRANGE " + ", ".join(f"{n} {r.max_abs:.4g}" for n, r in band.items()))
    assert states > 300.0                                   # the gap's image g y
    assert max(band[f"band.b{i}"].max_abs for i in (1, 2)) <= states
    vf = variable_formats(ranges, word=32, guard=3)
    formats = {f.name: f.memory for f in vf.formats}
    run = replay_fixed(recs, tables, vf.working, formats)
    hit = {n: c for n, c in run.overflows.items() if n.startswith("band.")}
    assert not hit and run.working_overflows == 0, (hit, run.working_overflows)
    b_fixed = np.concatenate(run.values["band.b2"])
    b_float = np.concatenate(record(recs, tables)[0]["band.b2"])
    assert np.max(np.abs(b_fixed - b_float)) < 1e-3
