"""Benchmarks: python -m benchmarks SUITE (the suites of host.cmd_bench.SUITES, listed by
``rotorfdi bench --help``); python -m benchmarks.longrun on its own."""
