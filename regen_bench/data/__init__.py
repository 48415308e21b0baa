"""Data: the dataset type, loaders (synthetic, Buetepage CSV, archive, NuiSI,
Buetepage human-robot), writers and preprocessing."""

from .archive import load_archive, write_archive
from .buetepage import load_buetepage, write_buetepage
from .errors import DataError
from .frames import FRAMES, apply_frame
from .legacy import load_buetepage_hr, load_nuisi
from .loaders import LOADERS, load_dataset, loader_options
from .prepare import SEGMENT_SOURCES, SETTINGS, PreparedData, prepare_dataset
from .preprocess import (
    Normalizer,
    pad_sequences,
    resample_dataset,
    resample_trajectory,
    select_dofs,
    split_train_test,
    stratified_kfold,
)
from .skeleton import UPPER_BODY_JOINTS, dof_names, joint_names, skeleton_edges
from .synthetic import generate_synthetic
from .types import InteractionDataset, Recording, Segment
from .vocabulary import INTERACTION_NAMES, SEGMENT_CYCLIC, SEGMENT_NAMES

__all__ = [
    "DataError",
    "FRAMES",
    "INTERACTION_NAMES",
    "InteractionDataset",
    "LOADERS",
    "Normalizer",
    "PreparedData",
    "Recording",
    "SEGMENT_CYCLIC",
    "SEGMENT_NAMES",
    "SEGMENT_SOURCES",
    "SETTINGS",
    "Segment",
    "UPPER_BODY_JOINTS",
    "apply_frame",
    "dof_names",
    "generate_synthetic",
    "joint_names",
    "load_archive",
    "load_buetepage",
    "load_buetepage_hr",
    "load_dataset",
    "load_nuisi",
    "loader_options",
    "pad_sequences",
    "prepare_dataset",
    "resample_dataset",
    "resample_trajectory",
    "select_dofs",
    "skeleton_edges",
    "split_train_test",
    "stratified_kfold",
    "write_archive",
    "write_buetepage",
]
