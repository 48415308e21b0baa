"""regen_bench: a benchmark harness for the ReGen pipeline (RWAE + gating + BIPs)."""

__version__ = "0.1.0"
__all__ = ["__version__"]
