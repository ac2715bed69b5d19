"""`rotorfdi paper --seeds` and `--baseline`, `rotorfdi bench baseline`: the seed spec, the
per-seed summary, and one small end-to-end run (rotor kit, CT, seeds 1:2, one recall restart).
"""

import json

import numpy as np
import pytest

from host.cli import main
from host.paper import parse_seeds, seed_summary


@pytest.mark.parametrize("spec, seeds", [
    ("1:5", (1, 2, 3, 4, 5)), ("101:103", (101, 102, 103)), ("4:4", (4,)), ("1,2,5", (1, 2, 5)),
    ("7", (7,)), (" 0:1 ", (0, 1)), ("3, 1", (3, 1)),
])
def test_paper_seeds_spec_good(spec, seeds):
    assert parse_seeds(spec) == seeds


@pytest.mark.parametrize("spec", ["", "a", "1:", ":3", "3:1", "1:2:3", "1,,2", "1,1", "1.5",
                                  "-1", "0,-2", "1-3", "1;2"])
def test_paper_seeds_spec_bad_is_exit_2_with_one_line(capsys, spec):
    assert main(["paper", f"--seeds={spec}", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("rotorfdi paper: error: --seeds"), err


def test_paper_seed_and_seeds_together_is_a_usage_error(capsys):
    assert main(["paper", "--seed", "1", "--seeds", "1:2"]) == 2
    assert "not both" in capsys.readouterr().err


def test_bench_seeds_bad_spec_and_foreign_options_are_usage_errors(capsys):
    assert main(["bench", "baseline", "--seeds", "3:1"]) == 2
    assert capsys.readouterr().err.startswith("rotorfdi bench: error: --seeds '3:1'")
    assert main(["bench", "formats", "--seeds", "1:2"]) == 2
    assert "not a setting of the formats suite" in capsys.readouterr().err


def test_paper_seed_summary_mean_sample_sd_worst():
    s = seed_summary((1, 2, 3), [0.9, 0.7, 0.8])
    assert s["mean"] == pytest.approx(0.8) and s["sd"] == pytest.approx(0.1)   # ddof = 1
    assert s["min"] == 0.7 and s["worst_seed"] == 2
    one = seed_summary((5,), [0.95])
    assert one == {"mean": 0.95, "sd": None, "min": 0.95, "worst_seed": 5}


def _json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1                       # exactly one JSON object on stdout
    return json.loads(out)


def test_paper_seeds_end_to_end_json_with_the_baseline_in_the_same_run(capsys):
    out = _json(capsys, ["paper", "--rig", "rotor-kit", "--model", "ct", "--seeds", "1:2",
                         "--restarts", "1", "--baseline", "--json"])
    assert out["seeds"] == [1, 2]
    per = np.array(out["accuracy_per_seed"])
    assert per.shape == (2,)
    per_set = 1 / 60                                  # 6 conditions x 1 restart x 10 sets
    assert np.allclose(np.round(per / per_set) * per_set, per)
    assert out["accuracy_mean"] == pytest.approx(per.mean()) == out["accuracy"]
    assert out["accuracy_sd"] == pytest.approx(np.std(per, ddof=1))
    assert out["accuracy_min"] == per.min()
    assert out["worst_seed"] == out["seeds"][int(np.argmin(per))]
    assert len(out["c3x_accuracy_per_seed"]) == len(out["agreement_per_seed"]) == 2
    assert all(0.0 <= a <= 1.0 for a in out["agreement_per_seed"])
    assert out["c3x_accuracy"] == pytest.approx(np.mean(out["c3x_accuracy_per_seed"]))
    assert len(out["selected_features_per_seed"]) == 2
    # the mean confusion over the seeds: % of each true condition, diagonal mean = accuracy
    conf = np.array(out["confusion"])
    assert conf.shape == (6, 6) and np.allclose(conf.sum(axis=1), 100.0, atol=0.5)
    assert (out["rows"], out["columns"]) == ("true condition", "result")
    assert np.mean(np.diag(conf)) == pytest.approx(100 * out["accuracy"], abs=0.1)
    base = out["baseline"]                                    # both classifiers, same sets
    assert base["best"] == max(("centroid", "forest"),
                               key=lambda n: base[n]["accuracy_mean"])
    # one baseline implementation: the bench suite on the same seeds' records gives the same
    bench = _json(capsys, ["bench", "baseline", "--seeds", "1:2", "--restarts", "1", "--json"])
    assert bench["suite"] == "baseline"
    res = bench["results"]
    assert res["rig"] == "rotor-kit" and res["seeds"] == [1, 2] and res["best"] == base["best"]
    for name in ("centroid", "forest"):
        b = base[name]
        bconf = np.array(b["confusion"])                      # oriented as "confusion"
        assert bconf.shape == (6, 6) and np.allclose(bconf.sum(axis=1), 100.0, atol=0.5)
        acc = np.array(b["accuracy_per_seed"])
        assert acc.shape == (2,) and np.all((0 <= acc) & (acc <= 1))
        assert np.allclose(np.round(acc / per_set) * per_set, acc)
        assert b["accuracy_mean"] == pytest.approx(acc.mean())
        assert b["accuracy_sd"] == pytest.approx(np.std(acc, ddof=1))
        assert b["accuracy_min"] == acc.min()
        assert b["worst_seed"] == out["seeds"][int(np.argmin(acc))]
        assert np.mean(np.diag(bconf)) == pytest.approx(100 * b["accuracy_mean"], abs=0.1)
        r = res[name]
        assert r["accuracy_per_seed"] == b["accuracy_per_seed"], name
        assert r["accuracy_mean"] == pytest.approx(b["accuracy_mean"])
        assert r["accuracy_sd"] == pytest.approx(b["accuracy_sd"])
        assert r["accuracy_min"] == b["accuracy_min"]
        assert np.trace(np.array(r["confusion_per_seed"]), axis1=1, axis2=2).tolist() == \
            [round(60 * a) for a in acc]


def test_paper_one_seed_keeps_the_single_seed_keys(capsys):
    out = _json(capsys, ["paper", "--seed", "2", "--restarts", "1", "--json"])
    assert out["seeds"] == [2] and out["accuracy_per_seed"] == [out["accuracy"]]
    assert out["accuracy_sd"] is None and out["accuracy_min"] == out["accuracy"]
    assert out["selected_features"] == out["selected_features_per_seed"][0]
    assert out["table1_agreement"]["cells"] == 50
    assert out["agreement_with_float64"] == out["agreement_per_seed"][0]
    # float64 recall on the c3x-rounded tables against the float64 tables: a share of 60 sets
    table_agreement = out["agreement_c3x_tables_in_float64_per_seed"]
    assert out["agreement_c3x_tables_in_float64"] == table_agreement[0]
    assert 0 <= table_agreement[0] <= 1
    assert round(60 * table_agreement[0]) == pytest.approx(60 * table_agreement[0])
    assert "baseline" not in out
