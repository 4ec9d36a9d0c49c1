"""Benchmarks (not tests): ``python -m olaf.bench.physics``."""
