"""Benchmarks: python -m benchmarks formats|kernels|sim|firmware|fast|baseline (the suites of
host.cmd_bench); python -m benchmarks.longrun on its own."""
