"""Benchmarks: python -m benchmarks SUITE (the suites of host.cli.cmd_bench.SUITES, listed by
``rotorfdi bench --help``); python -m benchmarks.longrun on its own."""
