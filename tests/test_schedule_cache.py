"""The modelled schedules are built once per process for each firmware that would build the
same ones (firmware_model.modelled.model_schedules): a cached run prices every kernel as a
run that built its schedules itself."""

import numpy as np
import pytest

from firmware_model import modelled
from firmware_model.tables import FeatureSelection, InputScaling
from firmware_model.target import Target, TargetConfig
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.sim import simulate

from small_network import small_net as _net


def _image(seed, *, rules=3, model="ct"):
    """A small network's c3x tables (n = 3 inputs, ``rules`` rules, 4 consequent terms);
    ``seed`` draws its numbers, ``rules`` its structure."""
    n = 3
    net = _net(n, rules, terms=4, seed=seed)
    idx = tuple(range(0, 2 * n, 2))
    sel = FeatureSelection(idx, tuple(feature_names(model)[i] for i in idx))
    return export_tables(net, config=default_config(model, window=64), selection=sel,
                         scaling=InputScaling(np.zeros(n), np.ones(n)), number_format="c3x")


@pytest.fixture(scope="module")
def rec():
    return [simulate("rotor-kit", "imbalance", seconds=1.5, seed=3)]


def _kernels(image, rec, **config):
    target = Target(TargetConfig(fmt="c3x", settle_s=0.5, **config))
    assert target.boot(image).loaded
    trace = target.run(rec)
    return {k: (s.min, s.max, s.mean) for k, s in trace.kernels.items()}


def _uncached(image, rec, **config):
    modelled._SCHEDULES.clear()
    return _kernels(image, rec, **config)


def test_a_second_run_reuses_the_schedules(rec, monkeypatch):
    """The second run of the same tables builds nothing and prices every kernel alike."""
    image = _image(0)
    first = _uncached(image, rec)
    built = []
    monkeypatch.setattr(modelled, "_modelled",
                        lambda fw: built.append(fw) or pytest.fail("schedules rebuilt"))
    assert _kernels(image, rec) == first
    assert built == []


@pytest.mark.parametrize("change", [
    pytest.param({"config": {"placement": "external"}}, id="placement"),
    pytest.param({"seed": 1}, id="network-numbers"),
    pytest.param({"rules": 4}, id="network-structure"),
])
def test_a_different_firmware_gets_its_own_schedules(rec, change):
    """A firmware differing in where its arrays sit or in its network is priced as if it had
    built its schedules alone, after a run of the first one filled the cache."""
    base = _image(0)
    other = _image(change.get("seed", 0), rules=change.get("rules", 3))
    config = change.get("config", {})
    alone = _uncached(other, rec, **config)
    _uncached(base, rec)
    assert _kernels(other, rec, **config) == alone
    if "config" in change:            # an external recall is slower: the key must hold it
        assert alone["sonfin"] != _kernels(base, rec)["sonfin"]


def test_the_cache_keeps_the_most_recent_firmwares(rec):
    """A full cache drops its oldest entry for a new firmware."""
    modelled._SCHEDULES.clear()
    for k in range(modelled._SCHEDULES_KEPT):
        modelled._SCHEDULES[("filler", k)] = {}
    _kernels(_image(0), rec)
    assert len(modelled._SCHEDULES) == modelled._SCHEDULES_KEPT
    assert ("filler", 0) not in modelled._SCHEDULES
    assert ("filler", 1) in modelled._SCHEDULES
    modelled._SCHEDULES.clear()
