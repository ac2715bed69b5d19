"""SonfinNetwork refuses inconsistent shapes and values, naming what is wrong."""

import numpy as np
import pytest

from dsp.sonfin_tables import SonfinNetwork


def _net(**change):
    fields = dict(
        mf_input=np.array([0, 0, 1]), mf_centre=np.array([-1.0, 1.0, 0.0]),
        mf_width=np.array([0.5, 0.5, 1.0]), rule_mf=np.array([[0, 2], [1, 2]]),
        consequent=np.zeros((3, 2, 3)), term_mask=np.zeros((3, 2, 2), dtype=bool),
        labels=("normal", "imbalance", "looseness"))
    fields.update(change)
    return SonfinNetwork(**fields)


def test_sonfin_network_valid_sizes():
    net = _net()
    assert (net.n_inputs, net.n_rules, net.n_outputs) == (2, 2, 3)


@pytest.mark.parametrize("change, field", [
    (dict(mf_width=np.array([0.5, 0.0, 1.0])), "mf_width"),
    (dict(rule_mf=np.array([[0, 0], [1, 2]])), "rule_mf inputs"),
    (dict(rule_mf=np.array([[0, 7], [1, 2]])), "rule_mf"),
    (dict(consequent=np.ones((3, 2, 3))), "masked terms are zero"),
    (dict(mf_centre=np.array([np.nan, 1.0, 0.0])), "finite"),
    (dict(consequent=np.zeros((2, 2, 3))), "consequent"),
])
def test_sonfin_network_inconsistent_field_is_named(change, field):
    with pytest.raises(ValueError, match=field):
        _net(**change)
