"""Segmentation: zero-crossing-velocity boundaries (zcv: all DOFs; motion: what moves, with structure
repair), segment labels (labels) and their quality (quality)."""

from .labels import (
    LABEL_FILE_COLUMNS,
    class_weights,
    frame_targets,
    label_by_structure,
    read_label_file,
    segment_phase,
    write_label_file,
)
from .motion import MotionParams, MotionSegmentation, segment_by_motion
from .quality import is_valid_structure, segmentation_quality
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
    "MotionParams",
    "MotionSegmentation",
    "is_valid_structure",
    "segment_by_motion",
    "segmentation_quality",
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
