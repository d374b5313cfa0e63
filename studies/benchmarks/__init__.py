"""Benchmarks: scripts (not tests) that time regenopt against baselines; run with
``python -m studies.benchmarks.<name>``."""
