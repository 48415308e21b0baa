"""Segmentation: zero-crossing-velocity boundaries (zcv) and segment labels (labels)."""

from .labels import (
    LABEL_FILE_COLUMNS,
    class_weights,
    frame_targets,
    label_by_structure,
    read_label_file,
    segment_phase,
    write_label_file,
)
from .zcv import (
    DEFAULT_ZCV_THRESHOLD,
    ZCVSignals,
    approximate_velocity,
    find_still_runs,
    find_zcv_boundaries,
    match_boundaries,
    split_at_boundaries,
    zcv_signals,
)

__all__ = [
    "DEFAULT_ZCV_THRESHOLD",
    "LABEL_FILE_COLUMNS",
    "ZCVSignals",
    "approximate_velocity",
    "class_weights",
    "find_still_runs",
    "find_zcv_boundaries",
    "frame_targets",
    "label_by_structure",
    "match_boundaries",
    "read_label_file",
    "segment_phase",
    "split_at_boundaries",
    "write_label_file",
    "zcv_signals",
]
