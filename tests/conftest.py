"""pytest-xdist's ``-n auto`` (pyproject.toml addopts): one worker per CPU this process may run
on, not psutil's count of physical cores (1 on some 2-vCPU machines, which would run the suite
serially)."""

import os


def pytest_xdist_auto_num_workers(config) -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
