"""Reporting: tidy results -> tables (csv/md/tex), figures (png/pdf), GIFs and an index.

``regen-report`` (:func:`regen_bench.reporting.cli.main`) is the entry point;
:func:`load_results` and the table/plot functions are usable from a notebook.
Importing this package does not import matplotlib; the figure modules do.
"""

from regen_bench.reporting.collect import ReportError, Results, load_results
from regen_bench.reporting.cli import build_report, main

__all__ = ["ReportError", "Results", "load_results", "build_report", "main"]
