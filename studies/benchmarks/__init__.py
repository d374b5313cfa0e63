"""Benchmark scripts (run as ``python -m studies.benchmarks.<name>``); they report, not assert."""
