"""Statistical comparison of our EnKF / PF with the reference library's (``ensemble/`` folder
of ``../shared/reference/intprim/``).

:func:`run_seeds` replays the reference protocol (one observation column per call, the
50-sample trajectory from the estimate) over many seeds; :func:`summarise` computes the same
per-element mean, std (ddof 1) and blocked kurtosis as the reference; :func:`check_array`
is the reference README's recommended test. Used by ``tests/test_bip_ensemble.py`` and by
``python -m regen_bench.bench bip --reference DIR``.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .basis import make_basis
from .ensemble_filter import EnsembleFilter, ParticleFilter
from .golden import load_case, reference_demos
from .primitive import Primitive, fit_primitive

__all__ = ["ENSEMBLE_CASES", "VARIANTS", "load_ensemble_case", "reference_primitive", "make_variant_filter",
           "run_seeds", "summarise", "check_array", "compare_variant", "ARRAYS"]

log = logging.getLogger(__name__)

ENSEMBLE_CASES = ("small", "latent", "cyclic")
#: variant key -> (filter kind, init, ensemble size or None for the demos)
VARIANTS = {"enkf_demos": ("enkf", "demos", None), "enkf_prior200": ("enkf", "prior", 200),
            "pf_demos": ("pf", "demos", None), "pf_prior200": ("pf", "prior", 200)}
ARRAYS = ("phase", "state_mean", "traj_ctl", "final_weights", "phase_unwrapped")


def load_ensemble_case(ref_dir, case: str) -> tuple[dict, dict, dict]:
    """``(inputs, ekf_outputs, ensemble_stats)`` of one case."""
    ref_dir = Path(ref_dir)
    inputs, outputs = load_case(ref_dir, case)
    path = ref_dir / "ensemble" / f"ensemble_{case}.npz"
    if not path.is_file():
        raise FileNotFoundError(f"reference file not found: {path}")
    with np.load(path, allow_pickle=False) as z:
        stats = {k: z[k] for k in z.files}
    return inputs, outputs, stats


def reference_primitive(inputs: dict, stats: dict) -> Primitive:
    """The reference's Gaussian primitive (B = 8, scale 0.02) on the stored demonstrations."""
    basis = make_basis("gaussian", int(stats["basis_degree"]), float(stats["basis_scale"]))
    # the observation noise is estimated as the reference does (checked by test_bip_reference);
    # the controlled DOFs' inflated noise is the filters' ``controlled_noise``
    return fit_primitive(reference_demos(inputs), basis, cyclic=bool(stats["cyclical"]))


def make_variant_filter(prim: Primitive, stats: dict, variant: str, mode: str, seed):
    """A filter of ``variant`` (see :data:`VARIANTS`) with the reference's settings."""
    kind, init, size = VARIANTS[variant]
    cls = EnsembleFilter if kind == "enkf" else ParticleFilter
    ctl = np.asarray(stats["controlled_dofs"])
    kwargs = dict(observed_dofs=stats["active_dofs"], mode=mode, n_members=size, init=init,
                  process_var=float(stats["proc_var"]), time_delta=float(stats["time_delta"]),
                  phase_var=float(stats["initial_phase_var"][0]),
                  controlled_noise=float(np.diag(stats["obs_noise"])[ctl[0]]),
                  cyclic=bool(stats["cyclical"]), seed=seed)
    if kind == "pf":
        kwargs["resample_ratio"] = float(stats["pf_num_effective_ratio"])
    return cls(prim, **kwargs)


def run_seeds(prim: Primitive, inputs: dict, stats: dict, variant: str, mode: str, seeds) -> dict:
    """Per-seed arrays of the reference protocol -> dict of ``(R, ...)`` arrays:
    ``phase`` ``(R, n)``, ``state_mean`` ``(R, n, S)``, ``traj_ctl`` ``(R, n, Dc, 50)``,
    ``final_weights`` ``(R, D * B)``, ``phase_unwrapped`` ``(R, n)``."""
    obs = np.ascontiguousarray(inputs["test_partial"].T)[:, np.asarray(stats["active_dofs"])]
    ctl = np.asarray(stats["controlled_dofs"])
    ns = int(stats["num_samples"])
    n = obs.shape[0]
    out = {"phase": [], "state_mean": [], "traj_ctl": []}
    for s in seeds:
        filt = make_variant_filter(prim, stats, variant, mode, s)
        sm = np.empty((n, 2 + prim.n_weights))
        tr = np.empty((n, ctl.size, ns))
        for t in range(n):
            filt.step(obs[t])
            sm[t] = filt.state_mean
            tr[t] = filt.generate(ns, dofs=ctl).T
        out["phase"].append(sm[:, 0].copy())
        out["state_mean"].append(sm)
        out["traj_ctl"].append(tr)
    res = {k: np.stack(v) for k, v in out.items()}
    res["final_weights"] = res["state_mean"][:, -1, 2:]
    drops = np.diff(res["phase"], axis=1) < -0.5
    res["phase_unwrapped"] = res["phase"] + np.concatenate(
        [np.zeros((len(res["phase"]), 1)), np.cumsum(drops, axis=1)], axis=1)
    return res


def _kurt(x: np.ndarray) -> np.ndarray:
    """Non-excess kurtosis over axis 0 (biased moments; 3 where the variance is 0)."""
    d = x - x.mean(axis=0)
    m2 = np.mean(d * d, axis=0)
    m4 = np.mean(d ** 4, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = m4 / (m2 * m2)
    return np.where(m2 > 0, k, 3.0)


def summarise(runs: dict, n_dofs: int, n_basis: int) -> dict:
    """``{array: (mean, std, kurt)}`` with the kurtosis expanded from the reference's blocks
    (state_mean: phase, velocity, then per DOF the max over its weights; traj_ctl: max over
    the samples), so all three have the array's per-step shape."""
    out = {}
    for name, x in runs.items():
        mean, std, kurt = x.mean(axis=0), x.std(axis=0, ddof=1), _kurt(x)
        if name == "state_mean":
            kb = kurt[:, 2:].reshape(kurt.shape[0], n_dofs, n_basis).max(axis=2)
            kurt = np.concatenate([kurt[:, :2], np.repeat(kb, n_basis, axis=1)], axis=1)
        elif name == "traj_ctl":
            kurt = np.repeat(kurt.max(axis=2, keepdims=True), kurt.shape[2], axis=2)
        out[name] = (mean, std, kurt)
    return out


def _reference_summary(stats: dict, variant: str, name: str, n_dofs: int, n_basis: int):
    p = f"{variant}_{name}"
    mean, std, kurt = stats[f"{p}_mean"], stats[f"{p}_std"], stats[f"{p}_kurt"]
    if name == "state_mean":
        kurt = np.concatenate([kurt[:, :2], np.repeat(kurt[:, 2:], n_basis, axis=1)], axis=1)
    elif name == "traj_ctl":
        kurt = np.repeat(kurt[:, :, None], mean.shape[2], axis=2)
    return mean, std, kurt


def check_array(mo, so, ko, ro: int, mr, sr, kr, rr: int, zmax: float = 4.0, band: float = 1.25) -> dict:
    """The reference README's test on one array -> ``{"ok", "mean_fail", "max_z", "spread_fail"}``."""
    scale = np.abs(mr).max()
    eps = 1e-10 * (1 + scale)
    z = np.abs(mo - mr) / np.maximum(np.sqrt(so ** 2 / ro + sr ** 2 / rr), eps)
    kap = np.maximum(3.0, np.maximum(ko, kr))
    h = np.maximum(np.log(band), zmax * np.sqrt((kap - 1) / 4 * (1 / ro + 1 / rr)))
    deg = sr <= 1e-12 * (1 + scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        spread_ok = np.where(deg, (so <= 1e-9 * (1 + scale)) & (np.abs(mo - mr) <= 1e-9 * (1 + scale)),
                             np.abs(np.log(so / np.where(deg, 1, sr))) <= h)
    res = {"mean_fail": float(np.mean(z > zmax)), "max_z": float(z.max()),
           "spread_fail": float(np.mean(~spread_ok))}
    res["ok"] = bool(res["mean_fail"] <= 0.005 and res["max_z"] <= 6 and res["spread_fail"] <= 0.02)
    return res


def compare_variant(prim: Primitive, inputs: dict, stats: dict, case: str, variant: str, mode: str,
                    seeds) -> list[dict]:
    """One record per compared array: ``{"case", "variant", "mode", "array", "ok", ...}``."""
    seeds = list(seeds)
    runs = run_seeds(prim, inputs, stats, variant, mode, seeds)
    ours = summarise(runs, prim.n_dofs, prim.n_basis)
    rr = int(stats[f"{variant}_R"])
    recs = []
    for name in ARRAYS:
        if f"{variant}_{name}_mean" not in stats:
            continue
        mr, sr, kr = _reference_summary(stats, variant, name, prim.n_dofs, prim.n_basis)
        mo, so, ko = ours[name]
        rec = check_array(mo, so, ko, len(seeds), mr, sr, kr, rr, float(stats["test_zmax"]),
                          float(stats["test_ratio_band"]))
        rec.update(case=case, variant=variant, mode=mode, array=name,
                   max_abs_mean_diff=float(np.max(np.abs(mo - mr))))
        recs.append(rec)
    return recs
