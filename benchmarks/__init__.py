"""Benchmarks: python -m benchmarks formats|kernels|firmware."""
