"""``load_dataset(name, **options)``: one entry point for every data source."""

from __future__ import annotations

import inspect
from dataclasses import replace
from typing import Callable

from .archive import load_archive
from .buetepage import load_buetepage
from .errors import DataError
from .frames import apply_frame
from .legacy import load_buetepage_hr, load_nuisi
from .synthetic import generate_synthetic
from .types import InteractionDataset
from .vocabulary import INTERACTION_NAMES, SEGMENT_NAMES, canonical_interaction

__all__ = ["LOADERS", "DEFAULT_FRAME", "DEFAULT_UP_AXIS", "COMMON_OPTIONS", "load_dataset", "load_synthetic",
           "rename_interactions"]


def load_synthetic(seed: int = 0, n_recordings: int = 192, fps: float = 40.0, n_pairs: int = 8,
                   noise_std: float = 0.0015, incomplete_prob: float = 0.25, artifacts: bool = False,
                   interpolate_gaps: int = 0) -> InteractionDataset:
    """The synthetic set (``generate_synthetic``); ``interpolate_gaps`` is accepted for uniformity."""
    return generate_synthetic(seed=seed, n_recordings=n_recordings, fps=fps, n_pairs=n_pairs,
                              noise_std=noise_std, incomplete_prob=incomplete_prob, artifacts=artifacts)


LOADERS: dict[str, Callable[..., InteractionDataset]] = {
    "synthetic": load_synthetic,
    "archive": load_archive,
    "buetepage": load_buetepage,
    "nuisi": load_nuisi,
    "buetepage_hr": load_buetepage_hr,
}


# Frames per loader: a camera's skeletons (archive: people anywhere in the camera's view) -> the
# robot's frame; motion capture in a fixed lab frame (synthetic, buetepage: the thesis's own data) stays
# as recorded, as in the thesis (the robot frame is a variant there: built from a human partner's body,
# it adds that person's height and stance to every input, README "Coordinate frames"); NuiSI is already
# per-agent framed and the human-robot set's robot side is joint angles: both stay as recorded.
DEFAULT_FRAME: dict[str, str] = {"synthetic": "recorded", "archive": "robot", "buetepage": "recorded",
                                 "nuisi": "recorded", "buetepage_hr": "recorded"}
DEFAULT_UP_AXIS: dict[str, str] = {"synthetic": "z", "archive": "auto", "buetepage": "z",
                                   "nuisi": "z", "buetepage_hr": "z"}
# Options every loader accepts, applied after it: names, then frame.
COMMON_OPTIONS = ("label_map", "frame", "up_axis")


def loader_options(name: str) -> tuple[str, ...]:
    """Keyword options the named loader accepts (its own and ``COMMON_OPTIONS``)."""
    return tuple(inspect.signature(LOADERS[name]).parameters) + COMMON_OPTIONS


def rename_interactions(ds: InteractionDataset, label_map=None) -> InteractionDataset:
    """Interaction names through ``label_map`` ({from: to}), then the built-in aliases.

    Recordings whose names end up equal share one label. The four canonical
    interactions come first in their canonical order (label indices agree
    across datasets), other names after them in order of appearance. An
    unknown ``label_map`` key, or a name that collides with a segment class
    of the structure rule, is a ``DataError`` naming ``data.label_map``.
    """
    label_map = dict(label_map or {})
    unknown = sorted(set(map(str, label_map)) - set(ds.label_names))
    if unknown:
        raise DataError(f"data.label_map: unknown label(s) {unknown}; the dataset's labels are {list(ds.label_names)}")
    renamed = [canonical_interaction(str(label_map.get(n, n))) for n in ds.label_names]
    clash = sorted({n for n in renamed if n not in INTERACTION_NAMES and n in SEGMENT_NAMES})
    if clash:
        raise DataError(f"data.label_map: interaction name(s) {clash} equal a segment class of the structure "
                        f"rule {list(SEGMENT_NAMES)}; map them to another name, e.g. data.label_map={{{clash[0]}: "
                        f"{clash[0]}_interaction}}")
    present = [n for n in INTERACTION_NAMES if n in renamed]
    names = tuple(present + [n for n in dict.fromkeys(renamed) if n not in INTERACTION_NAMES])
    if names == tuple(ds.label_names):
        return ds
    new = [names.index(n) for n in renamed]
    recs = tuple(replace(r, label=new[r.label]) for r in ds.recordings)
    return replace(ds, recordings=recs, label_names=names,
                   meta={**ds.meta, "label_names_recorded": tuple(ds.label_names)})


def load_dataset(name: str, **options) -> InteractionDataset:
    """Load a dataset by loader name with its keyword options.

    name: ``"synthetic"`` (seed, n_recordings, ...), ``"archive"`` (path),
    ``"buetepage"`` (root), ``"nuisi"`` / ``"buetepage_hr"`` (path=None ->
    ``../shared/data/<name>/traj_data.npz`` from the working directory,
    allow_pickle=False). Every loader accepts ``interpolate_gaps`` (0) and
    ``COMMON_OPTIONS``: ``label_map`` ({from: to}, see ``rename_interactions``),
    ``frame`` (``recorded|agent|robot``, default ``DEFAULT_FRAME[name]``) and
    ``up_axis`` (``x|y|z|-x|-y|-z|auto``, default ``DEFAULT_UP_AXIS[name]``),
    see ``frames.apply_frame``. Unknown names or options raise ``ValueError``.
    """
    if name not in LOADERS:
        raise ValueError(f"data: unknown loader {name!r}; expected one of {sorted(LOADERS)}")
    options = dict(options)
    label_map = options.pop("label_map", None)
    frame = options.pop("frame", None) or DEFAULT_FRAME[name]
    up_axis = options.pop("up_axis", None) or DEFAULT_UP_AXIS[name]
    known = loader_options(name)
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"data={name}: unknown option(s) {unknown}; loader {name!r} accepts {list(known)}")
    required = [p.name for p in inspect.signature(LOADERS[name]).parameters.values()
                if p.default is inspect.Parameter.empty and p.name not in options]
    if required:
        raise ValueError(f"data={name}: missing required option(s) {required} (e.g. data.{required[0]}=...)")
    ds = rename_interactions(LOADERS[name](**options), label_map)
    return apply_frame(ds, str(frame), str(up_axis))
