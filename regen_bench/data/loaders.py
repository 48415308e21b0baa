"""``load_dataset(name, **options)``: one entry point for every data source."""

from __future__ import annotations

import inspect
from typing import Callable

from .archive import load_archive
from .buetepage import load_buetepage
from .legacy import load_buetepage_hr, load_nuisi
from .synthetic import generate_synthetic
from .types import InteractionDataset

__all__ = ["LOADERS", "load_dataset", "load_synthetic"]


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


def loader_options(name: str) -> tuple[str, ...]:
    """Keyword options the named loader accepts."""
    return tuple(inspect.signature(LOADERS[name]).parameters)


def load_dataset(name: str, **options) -> InteractionDataset:
    """Load a dataset by loader name with its keyword options.

    name: ``"synthetic"`` (seed, n_recordings, ...), ``"archive"`` (path),
    ``"buetepage"`` (root), ``"nuisi"`` / ``"buetepage_hr"`` (path=None ->
    ``../shared/data/<name>/traj_data.npz`` from the working directory,
    allow_pickle=False). Every loader accepts ``interpolate_gaps`` (0).
    Unknown names or options raise ``ValueError``.
    """
    if name not in LOADERS:
        raise ValueError(f"data: unknown loader {name!r}; expected one of {sorted(LOADERS)}")
    known = loader_options(name)
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"data={name}: unknown option(s) {unknown}; loader {name!r} accepts {list(known)}")
    required = [p.name for p in inspect.signature(LOADERS[name]).parameters.values()
                if p.default is inspect.Parameter.empty and p.name not in options]
    if required:
        raise ValueError(f"data={name}: missing required option(s) {required} (e.g. data.{required[0]}=...)")
    return LOADERS[name](**options)
