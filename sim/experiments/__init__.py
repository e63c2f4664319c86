"""Experiments built on many runs: capability bisection, ablations, benchmarks."""
