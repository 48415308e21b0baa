"""Tidy, self-describing per-cell records (see :mod:`regen_bench.tracking.records`)."""

from regen_bench.tracking.records import (FORMAT_VERSION, METRIC_COLUMNS, TABLE_43_METRICS, TABLE_44_METRICS,
                                          RecordError, atomic_write_bytes, atomic_write_text, read_json,
                                          read_status, write_csv, write_examples, write_json, write_status)

__all__ = ["FORMAT_VERSION", "METRIC_COLUMNS", "TABLE_43_METRICS", "TABLE_44_METRICS", "RecordError",
           "atomic_write_bytes", "atomic_write_text", "read_json", "read_status", "write_csv",
           "write_examples", "write_json", "write_status"]
