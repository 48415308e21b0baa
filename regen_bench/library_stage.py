"""The cached BIP library stage and the BIP config of a cell (split from :mod:`regen_bench.stages`).

The library is keyed by the representation (``raw`` or the network stage key + refit seed), the
segment level (Seg and SegW have the same segments) and the BIP config; the ``optimal`` metrics
read only the library, gate and test data (so CL Seg and CL SegW share them).
"""

from __future__ import annotations

from pathlib import Path

from regen_bench.cache import StageCache, stage_key
from regen_bench.stages import STAGE_VERSIONS, CellSpec, derive_seed

__all__ = ["library_key", "run_library_stage", "bip_config", "bip_filter_options"]


def library_key(spec: CellSpec, representation: str, data_key: str, segments_digest: str | None = None) -> str:
    """Key of the library stage (and so of the optimal-classification metrics read from it).

    The bip config enters whole, except the filter/library options (``bip.options``): only the
    ones the chosen filter reads and that differ from their defaults, so the thesis setting
    keeps the keys it had before those options existed."""
    from regen_bench.bip.options import FILTER_DEFAULTS, filter_settings

    bip = {k: v for k, v in spec.bip.items() if k not in FILTER_DEFAULTS}
    bip.update(filter_settings(spec.bip))
    if bip.get("selection", "intprim") == "intprim":  # the thesis default keeps the keys it had
        bip.pop("selection", None)
    cfg = {"representation": representation, "level": spec.level, "bip": bip,
           "zcv_threshold": spec.zcv_threshold, "segment_source": spec.segment_source}
    if segments_digest:  # ZCV or label-file segments: the demos depend on them
        cfg["segments"] = segments_digest
    return stage_key("library", STAGE_VERSIONS["library"], cfg, fingerprint=data_key, seed=spec.seed)


def run_library_stage(cache: StageCache, spec: CellSpec, prep, representation: str, data_key: str,
                      observed_rep, controlled_rep, perception=None):
    """Fit the per-class BIP library on the training split; returns (CacheHit, key).
    perception: the cell's (decodes latent BIP outputs), read by ``bip.selection=cv`` only."""
    from regen_bench.pipeline import build_library, collect_demos
    from regen_bench.pipeline.artifacts import save_library
    from regen_bench.pipeline.library import SINGLE_CLASS, collect_single

    key = library_key(spec, representation, data_key, prep.segments_digest())
    bcfg = bip_config(spec)

    def fit(recordings, cfg):
        demos, offsets = collect_demos(prep.segments, observed_rep, controlled_rep, recordings,
                                       len(prep.class_names))
        names, cyclic = prep.class_names, prep.class_cyclic
        if cfg.library == "single":  # one primitive over all training interactions
            demos, offsets = collect_single(demos, offsets)
            names, cyclic = (SINGLE_CLASS,), (bool(all(prep.class_cyclic)),)
        return build_library(demos, offsets, names, cyclic, observed_rep[0].shape[1], cfg), demos, offsets

    def compute(directory: Path):
        cfg, cv_rows = bcfg, []
        if bcfg.selection == "cv":
            from regen_bench.pipeline import GateConfig
            from regen_bench.pipeline.library_cv import select_by_cv

            gate = GateConfig(**{k: float(v) for k, v in spec.gate.items()})
            cfg, cv_rows = select_by_cv(lambda idx, c: fit(idx, c)[0], bcfg, prep.folds, gate, perception,
                                        observed_rep, prep.controlled, prep.targets)
        lib, demos, offsets = fit(prep.train_idx, cfg)
        names, cyclic = lib.class_names, lib.cyclic
        save_library(directory, demos, offsets, names, cyclic, observed_rep[0].shape[1], cfg, lib)
        return {"basis": list(lib.basis_choice), "n_demos": list(lib.n_demos), "noise_scale": cfg.noise_scale,
                "cv": cv_rows}

    return cache.get_or_compute("library", key, compute), key


def bip_config(spec: CellSpec):
    from regen_bench.pipeline import BipConfig

    b = spec.bip
    return BipConfig(mode=str(b["mode"]), criterion=str(b["criterion"]), selection=str(b.get("selection", "intprim")),
                     candidates=tuple(tuple(c) for c in b["candidates"]),
                     process_var=float(b["process_var"]), noise_scale=float(b["noise_scale"]),
                     controlled_noise=float(b["controlled_noise"]),
                     noise_floor=float(b.get("noise_floor", 1e-3)), anchor=bool(b.get("anchor", False)),
                     **bip_filter_options(b), seed=derive_seed(spec.seed, "bip-filter"))


def bip_filter_options(b: dict) -> dict:
    """The filter/library options of a bip config dict (absent: their defaults) as BipConfig fields."""
    from regen_bench.bip.options import FILTER_DEFAULTS

    out = {k: b.get(k, v) for k, v in FILTER_DEFAULTS.items()}
    for k in ("ensemble_size", "n_particles"):
        out[k] = None if out[k] is None else int(out[k])
    out["resample_ratio"], out["roughening"] = float(out["resample_ratio"]), float(out["roughening"])
    return out
