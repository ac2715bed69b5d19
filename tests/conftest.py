"""pytest-xdist's ``-n auto`` (pyproject.toml addopts): one worker per CPU this process may run
on, not psutil's count of physical cores (1 on some 2-vCPU machines, which would run the suite
serially)."""

import builtins
import os
import sys

import pytest


def pytest_xdist_auto_num_workers(config) -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


@pytest.fixture
def without_ross(monkeypatch):
    """``import ross`` (and its submodules) fails, as on a machine without the ``ross`` extra."""
    real_import = builtins.__import__

    def no_ross(name, *args, **kwargs):
        if name == "ross" or name.startswith("ross."):
            raise ImportError("No module named 'ross'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ross)
    monkeypatch.delitem(sys.modules, "ross", raising=False)
