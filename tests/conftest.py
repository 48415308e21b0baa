"""Test-session settings: one BLAS thread (set before numpy is imported), as the cells use.

The sampling BIP filters multiply many small matrices; OpenBLAS threads spinning on the shared
CI cores cost up to ~80x CPU time there (regen_bench/__main__.py sets the same default).
"""
import os

for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
