"""The refit networks of the reference cells, committed pickle-free, and their use instead of training.

A network stage (``rwae``, ``mtl``, ``classifier``, ``regressor``) publishes its refit models
in the stage cache as ``model_s<k>.pt`` (a ``torch.save`` of the state dict, loaded with
``weights_only=True``) beside ``model_s<k>.pt.json`` (the constructor's arguments) and
``search.json``. :func:`export_networks` copies those of every cell record under a results
folder, by stage key, into one folder (``paths.networks``, default ``results/reference-networks``)::

    index.json                       {"format", "stages": {key: {stage, bytes, files: {name: sha256}, cells}}}
    <stage>/<key>/model_s<k>.pt      the refit networks, one per refit seed
    <stage>/<key>/model_s<k>.pt.json
    <stage>/<key>/search.json        trials, chosen trial, refit epochs, loss shares
    <stage>/<key>/result.json        the stage's result (best parameters, value, compute seconds)

The learning curves (``search.json`` ``history``, ``search_history``) are emptied: they are the
bulk (MBs per thesis-profile stage) and each reference record keeps them in its ``history.csv``;
a cell evaluated on the reference networks writes no learning curves.

``networks=reference`` makes every network stage of a cell take its artifact from that folder
(:func:`compute_or_import`): the stage keys are the same as a training run's, so a cell whose
configuration a reference cell trained evaluates on the committed networks in seconds (a new BIP
filter, generator settings, gate), and a cell whose networks no reference trained fails with the
key it missed instead of training for hours.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from regen_bench.cache import load_json, save_json

__all__ = ["NETWORK_STAGES", "NETWORK_SOURCES", "export_networks", "import_network_stage",
           "compute_or_import", "check_networks"]

log = logging.getLogger(__name__)

NETWORK_STAGES = ("rwae", "mtl", "classifier", "regressor")
NETWORK_SOURCES = ("train", "reference")
INDEX_FILE = "index.json"
INDEX_FORMAT = 1
_SLIM_DROP = ("history", "search_history")  # in each record's history.csv


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _network_stages(record: dict) -> Iterable[tuple[str, str]]:
    """(stage, key) of every network stage a cell record lists (each outer fold's)."""
    for row in record.get("stages") or []:
        if isinstance(row, dict) and row.get("stage") in NETWORK_STAGES and row.get("key"):
            yield str(row["stage"]), str(row["key"])


def _copy_stage(source: Path, target: Path) -> dict[str, str]:
    """Copy one cached network stage ``source`` into ``target`` (slim search.json); files -> sha256."""
    models = sorted(source.glob("model_s*.pt"))
    if not models:
        raise ValueError(f"{source}: expected refit networks model_s<k>.pt; found none")
    target.mkdir(parents=True, exist_ok=True)
    for model in models:
        for path in (model, model.with_name(model.name + ".json")):
            if not path.is_file():
                raise ValueError(f"{source}: expected {path.name} beside {model.name}; it is missing")
            shutil.copyfile(path, target / path.name)
    search = load_json(source / "search.json")
    save_json(target / "search.json", {**search, **{k: [] for k in _SLIM_DROP if k in search}})
    meta = load_json(source / "meta.json")
    save_json(target / "result.json", dict(meta.get("result") or {}))
    return {p.name: _sha256(p) for p in sorted(target.iterdir()) if p.is_file()}


def export_networks(results: str | Path, cache_root: str | Path, out: str | Path, sweeps: str = "*") -> dict:
    """Copy the network stages of every ``<results>/<sweep>/<cell>/record.json`` (``sweep`` matching the
    glob ``sweeps``) from the stage cache ``cache_root`` (``<stage>/<key>/``) into ``out``; merge
    ``out/index.json``.

    Returns the index. A record whose network stage is not in the cache is an error naming both.
    """
    results, cache_root, out = Path(results), Path(cache_root), Path(out)
    index_path = out / INDEX_FILE
    index = load_json(index_path) if index_path.is_file() else {"format": INDEX_FORMAT, "stages": {}}
    records = sorted(results.glob(f"{sweeps}/*/record.json"))
    if not records:
        raise ValueError(f"export_networks: expected cell records {results}/{sweeps}/<cell>/record.json; found none")
    for path in records:
        cell = f"{path.parent.parent.name}/{path.parent.name}"
        for stage, key in _network_stages(load_json(path)):
            entry = index["stages"].setdefault(key, {"stage": stage, "cells": []})
            if cell not in entry["cells"]:
                entry["cells"].append(cell)
            if (out / stage / key / "result.json").is_file() and "files" in entry:
                continue
            source = cache_root / stage / key
            if not (source / "meta.json").is_file():
                raise ValueError(f"export_networks: {path} names {stage} stage {key}; the cache {cache_root} "
                                 f"has no complete artifact {source}")
            entry["files"] = _copy_stage(source, out / stage / key)
            entry["bytes"] = sum((out / stage / key / name).stat().st_size for name in entry["files"])
    out.mkdir(parents=True, exist_ok=True)
    save_json(index_path, index)
    total = sum(e.get("bytes", 0) for e in index["stages"].values())
    log.info("exported %d network stages (%.1f MB) to %s", len(index["stages"]), total / 1e6, out)
    return index


def check_networks(folder: str | Path) -> dict:
    """The index of a reference-networks folder, every file checked against its sha256."""
    folder = Path(folder)
    if not (folder / INDEX_FILE).is_file():
        raise ValueError(f"networks=reference: expected {folder / INDEX_FILE} (python -m regen_bench.reference_nets "
                         "export ...); it is missing")
    index = load_json(folder / INDEX_FILE)
    for key, entry in index["stages"].items():
        for name, digest in entry.get("files", {}).items():
            path = folder / entry["stage"] / key / name
            if not path.is_file() or _sha256(path) != digest:
                raise ValueError(f"{path}: missing or changed (sha256 in {folder / INDEX_FILE} differs)")
    return index


def import_network_stage(folder: str | Path, stage: str, key: str, directory: Path) -> dict:
    """Write the reference artifact ``stage/key`` of ``folder`` into the stage directory ``directory``
    (what the stage's compute would have written); returns the stage's recorded result."""
    source, index = Path(folder) / stage / key, Path(folder) / INDEX_FILE
    stages = load_json(index)["stages"] if index.is_file() else {}
    if not (source / "result.json").is_file():
        known = sorted(k for k, e in stages.items() if e.get("stage") == stage)
        raise ValueError(f"networks=reference: {folder} has no {stage} networks for key {key} (this cell's "
                         f"configuration differs from every reference cell's; {len(known)} {stage} keys there). "
                         "Train them (networks=train) or evaluate a configuration a reference cell trained")
    files = (stages.get(key) or {}).get("files") or {}
    for path in sorted(source.iterdir()):
        if path.name in files and _sha256(path) != files[path.name]:
            raise ValueError(f"{path}: changed since it was exported (its sha256 differs from {index}'s)")
        if path.name != "result.json":
            shutil.copyfile(path, directory / path.name)
    result = load_json(source / "result.json")
    log.info("%s/%s: the reference networks of %s (no training)", stage, key, folder)
    return {**result, "imported_from": "reference"}


def compute_or_import(cache, source: str, folder: str | Path, stage: str, key: str,
                      compute: Callable[[Path], Any]):
    """``cache.get_or_compute(stage, key, ...)``: train with ``compute`` (``networks=train``) or take
    the committed artifact (``networks=reference``); a cached artifact is reused either way."""
    if source == "train":
        return cache.get_or_compute(stage, key, compute)
    if source != "reference":
        raise ValueError(f"networks: expected one of {NETWORK_SOURCES}; got {source!r}")
    return cache.get_or_compute(stage, key, lambda d: import_network_stage(folder, stage, key, d))


def main(argv: list[str] | None = None) -> int:
    """``python -m regen_bench.reference_nets export --results DIR --cache DIR [--out DIR] [--sweeps GLOB]``
    | ``check [--out DIR]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m regen_bench.reference_nets")
    parser.add_argument("command", choices=("export", "check"))
    parser.add_argument("--results", default="results/reference", help="folder of <sweep>/<cell>/record.json")
    parser.add_argument("--cache", default="sweeps/cache", help="the stage cache that trained them")
    parser.add_argument("--out", default="results/reference-networks")
    parser.add_argument("--sweeps", default="*", help="a glob of sweep folders under --results")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    try:
        index = (export_networks(args.results, args.cache, args.out, args.sweeps) if args.command == "export"
                 else check_networks(args.out))
    except ValueError as err:
        log.error("%s", err)
        return 2
    total = sum(e.get("bytes", 0) for e in index["stages"].values())
    log.info("%s: %d network stages, %.1f MB, every file as indexed", args.out, len(index["stages"]), total / 1e6)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
