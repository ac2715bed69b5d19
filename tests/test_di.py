"""DI feature selection (Bai et al. 2000, section II): each verdict by hand-built samples.

Samples mu + k * (-1, -1, 0, 1, 1) have mean mu and ddof=1 standard deviation exactly k
(sum of squared deviations 4 k**2 over n - 1 = 4), so the edges of both tests are exact in
binary floating point when mu and k are dyadic.
"""

import numpy as np
import pytest

from host.di import di_select, render_di_table

PATTERN = np.array([-1.0, -1.0, 0.0, 1.0, 1.0])


def _col(mu, k):
    return mu + k * PATTERN


def _samples(normal_cols, fault_cols, fault="imbalance"):
    return {"normal": np.column_stack(normal_cols), fault: np.column_stack(fault_cols)}


def _v(normal, fault, **kw):
    rep = di_select(_samples([_col(*normal)], [_col(*fault)]), ["e"], **kw)
    return rep.verdicts["e", "imbalance"]


def test_di_pattern_has_exact_mean_and_std():
    x = _col(10.0, 0.5)
    assert np.mean(x) == 10.0 and np.std(x, ddof=1) == 0.5


def test_di_separated_large_shift_is_kept_with_direction():
    v = _v((10.0, 1.0), (15.0, 0.5))
    assert v.keep and v.direction == "+" and v.gap == 2.0 and v.rel_shift == 0.5
    assert _v((10.0, 1.0), (5.0, 0.5)).direction == "-"


def test_di_small_shift_fails_a_only():
    v = _v((10.0, 0.125), (11.5, 0.125))         # 15 % shift, regions far apart
    assert v.separated and not v.shift_ok and not v.keep and v.direction == "*"


def test_di_overlap_fails_b_only():
    v = _v((10.0, 1.0), (13.0, 1.0))             # 30 % shift, gap 3 - 4 < 0
    assert v.shift_ok and not v.separated and not v.keep


def test_di_shift_edge_exactly_20_percent_is_kept():
    assert _v((10.0, 0.0), (12.0, 0.0)).shift_ok
    assert not _v((10.0, 0.0), (11.9921875, 0.0)).shift_ok    # 12 - 2**-7


def test_di_touching_2sigma_regions_overlap():
    # normal [8, 12], fault [12, 14]: they share the point 12
    assert not _v((10.0, 1.0), (13.0, 0.5)).separated
    assert _v((10.0, 1.0), (13.0078125, 0.5)).separated       # 13 + 2**-7


def test_di_thresholds_are_configurable():
    assert _v((10.0, 0.125), (11.5, 0.125), shift=0.1).keep
    assert _v((10.0, 1.0), (13.0, 1.0), n_sigma=1.0).keep


def test_di_zero_normal_mean_uses_normal_range():
    v = _v((0.0, 1.0), (5.0, 0.5))               # range of normal = 2, shift 5 = 250 %
    assert v.relative_to == "range" and v.rel_shift == 2.5 and v.keep


def test_di_selects_exactly_the_separable_features_union_over_faults():
    rng = np.random.default_rng(3)
    n = 128
    normal = np.column_stack([rng.normal(10, 0.2, n), rng.normal(5, 0.2, n), rng.normal(1, 0.2, n)])
    faults = {
        "imbalance": np.column_stack([rng.normal(14, 0.2, n), rng.normal(5, 0.2, n),
                                      rng.normal(1, 0.2, n)]),
        "looseness": np.column_stack([rng.normal(10, 0.2, n), rng.normal(2, 0.2, n),
                                      rng.normal(1.1, 0.2, n)]),
    }
    rep = di_select({"normal": normal, **faults}, ["wn", "xi", "e"])
    assert rep.selected == ("wn", "xi")
    assert rep.signature().tolist() == [[True, False], [False, True], [False, False]]
    assert rep.selected_indices() == (0, 1)


def test_di_table_shows_each_verdict():
    s = _samples([_col(10, 1), _col(10, 0.125), _col(10, 1)],
                 [_col(15, 0.5), _col(11.5, 0.125), _col(13, 1)])
    text = render_di_table(di_select(s, ["a", "b", "c"]))
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines()[1:4]}
    assert rows == {"a": ["+", "yes"], "b": ["*a", "no"], "c": ["*b", "no"]}
    assert "selected 1 of 3: a" in text


@pytest.mark.parametrize("samples, match", [
    ({"imbalance": np.ones((5, 1))}, "normal"),
    ({"normal": np.ones((5, 1)), "x": np.ones((5, 2))}, "condition 'x'"),
    ({"normal": np.ones((5, 1)), "x": np.full((5, 1), np.nan)}, "feature 'e'"),
    ({"normal": np.ones((2, 1)), "x": np.ones((5, 1))}, "2 samples"),
])
def test_di_bad_input_names_condition_or_feature(samples, match):
    with pytest.raises(ValueError, match=match):
        di_select(samples, ["e"])


def test_strongest_keeps_each_faults_best_symptoms_round_robin():
    """Four features, two faults, normal at 10 (sigma 0.05, so test B passes any shift > 0.2).
    Kept cells and their shifts: imbalance a 40, b 30, c 3; looseness a 2 (the 20 % edge),
    d 10; looseness's b (10 %) is not kept.  Units all 1: round-robin by strength takes
    imbalance's a, looseness's d, then imbalance's b, so n = 3 leaves c out; the result keeps
    input order.  With c's unit 0.01 its shift is 300 units, imbalance's strongest."""
    from host.di import strongest
    normal = [_col(10.0, 0.05)] * 4
    imb = [_col(50.0, 0.05), _col(40.0, 0.05), _col(13.0, 0.05), _col(10.0, 0.05)]
    loose = [_col(12.0, 0.05), _col(11.0, 0.05), _col(10.0, 0.05), _col(20.0, 0.05)]
    samples = {"normal": np.column_stack(normal), "imbalance": np.column_stack(imb),
               "looseness": np.column_stack(loose)}
    rep = di_select(samples, ["a", "b", "c", "d"])
    assert rep.selected == ("a", "b", "c", "d")
    assert not rep.verdicts["b", "looseness"].keep
    units = {"a": 1.0, "b": 1.0, "c": 1.0, "d": 1.0}
    assert strongest(rep, units, 3) == ("a", "b", "d")
    assert strongest(rep, units, 2) == ("a", "d")
    assert strongest(rep, units, 4) == rep.selected
    assert strongest(rep, dict(units, c=0.01), 2) == ("c", "d")
    with pytest.raises(ValueError, match="at least one"):
        strongest(rep, units, 0)
