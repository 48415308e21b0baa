"""Save and load a cell's trained pipeline without pickles (JSON + npz + torch state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from regen_bench.bip.options import FILTER_DEFAULTS
from regen_bench.pipeline.gating import GateConfig
from regen_bench.pipeline.library import BipConfig, PrimitiveLibrary, fit_noise

__all__ = ["save_library", "load_library", "save_pipeline"]


def save_library(directory: Path, demos, offsets, class_names, cyclic, n_observed: int,
                 config: BipConfig, library: PrimitiveLibrary) -> None:
    """Store a library as its demonstrations + chosen bases; loading refits (cheap, exact)."""
    from regen_bench.cache import save_arrays, save_json

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for k, d in enumerate(demos):
        for i, demo in enumerate(d):
            arrays[f"c{k}_d{i}"] = np.asarray(demo, dtype=np.float64)
    save_arrays(directory / "demos.npz", **arrays)
    save_json(directory / "library.json", {
        "class_names": list(class_names), "cyclic": [bool(c) for c in cyclic],
        "n_observed": int(n_observed), "n_demos": [len(d) for d in demos],
        "offsets": [[list(map(float, o)) for o in off] for off in offsets],
        "basis": [None if b is None else list(b) for b in _basis_specs(library)],
        "basis_choice": list(library.basis_choice),
        "config": {"mode": config.mode, "criterion": config.criterion, "selection": config.selection,
                   "candidates": [list(c) for c in config.candidates],
                   "process_var": config.process_var, "noise_scale": config.noise_scale,
                   "controlled_noise": config.controlled_noise, "noise_floor": config.noise_floor, "anchor": config.anchor,
                   **{k: getattr(config, k) for k in (*FILTER_DEFAULTS, "seed")}},
        "selection": library.selection,
    })


def _basis_specs(library: PrimitiveLibrary):
    out = []
    for p in library.primitives:
        if p is None:
            out.append(None)
            continue
        b = p.basis
        scale = getattr(b, "scale", None)
        out.append([b.kind, int(b.degree), None if scale is None else float(scale),
                    float(getattr(b, "start", 0.0)), float(getattr(b, "end", 1.01))])
    return out


def load_library(directory: Path) -> PrimitiveLibrary:
    """Rebuild a library saved by :func:`save_library` (same numbers as when saved)."""
    from regen_bench.bip import fit_primitive, make_basis
    from regen_bench.cache import load_arrays, load_json

    directory = Path(directory)
    meta = load_json(directory / "library.json")
    arrays = load_arrays(directory / "demos.npz")
    c = meta["config"]
    config = BipConfig(mode=c["mode"], criterion=c["criterion"], selection=c.get("selection", "intprim"),
                       candidates=tuple(tuple(x) for x in c["candidates"]), process_var=c["process_var"],
                       noise_scale=c["noise_scale"], controlled_noise=c["controlled_noise"],
                       noise_floor=c.get("noise_floor", 1e-3), anchor=bool(c.get("anchor", True)),
                       seed=int(c.get("seed", 0)), **{k: c.get(k, v) for k, v in FILTER_DEFAULTS.items()})
    prims = []
    n_dofs = None
    for k, spec in enumerate(meta["basis"]):
        if spec is None:
            prims.append(None)
            continue
        demos = [arrays[f"c{k}_d{i}"] for i in range(meta["n_demos"][k])]
        n_dofs = demos[0].shape[1]
        kind, deg, scale, start, end = spec
        basis = make_basis(kind, degree=deg, scale=scale, start=start, end=end)
        offs = [tuple(o) for o in meta["offsets"][k]]
        prims.append(fit_primitive(demos, basis, phase_offsets=offs, cyclic=bool(meta["cyclic"][k]),
                                   noise=fit_noise(demos, basis, offs, config.noise_floor)))
    return PrimitiveLibrary(primitives=tuple(prims), class_names=tuple(meta["class_names"]),
                            cyclic=tuple(meta["cyclic"]), n_observed=int(meta["n_observed"]),
                            n_controlled=int(n_dofs - meta["n_observed"]), config=config,
                            basis_choice=tuple(meta["basis_choice"]), n_demos=tuple(meta["n_demos"]),
                            selection=meta.get("selection", []))


def save_pipeline(directory: Path, *, kind: str, library_dir: Path, nets: dict, observed_norm,
                  controlled_norm, gate: GateConfig, input_mode: str = "absolute") -> Path:
    """Write ``directory/manifest.json`` + copies of the nets and the library (``input``: model.input,
    written only when not the thesis's ``absolute``)."""
    import shutil

    from regen_bench.cache import save_json
    from regen_bench.nets import save_model

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    lib = directory / "library"
    if lib.exists():
        shutil.rmtree(lib)
    shutil.copytree(library_dir, lib)
    for role, net in nets.items():
        save_model(net, directory / f"{role}.pt")
    manifest = {
        "kind": kind, "nets": sorted(nets),
        "observed_norm": observed_norm.to_dict(), "controlled_norm": controlled_norm.to_dict(),
        "gate": {"y_threshold": gate.y_threshold, "delta_threshold": gate.delta_threshold},
    }
    if input_mode != "absolute":
        manifest["input"] = input_mode
    save_json(directory / "manifest.json", manifest)
    return directory
