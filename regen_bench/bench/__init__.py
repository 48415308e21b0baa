"""Benchmarks: ``python -m regen_bench.bench <bip|train|pipeline> [--json] [...]``."""
