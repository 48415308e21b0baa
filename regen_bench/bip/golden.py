"""Comparison of our BIP engine with the reference outputs in ``../shared/reference/intprim/``.

The reference stores arrays as DOFs x time; ours are time x DOFs, so every comparison
transposes. Metric (reference README): ``max|ours - ref| / max|ref|`` over the whole array,
absolute error for the phase. Used by ``tests/test_bip_reference.py`` and by
``python -m regen_bench.bench bip --reference DIR``.
"""
from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from .basis import make_basis
from .filter import BipFilter
from .primitive import Primitive, fit_primitive, fit_weights
from .selection import select_basis

__all__ = ["CASES", "load_case", "reference_demos", "rel_error", "compare_training", "compare_filter",
           "compare_selection", "compare_all", "TOLERANCES"]

log = logging.getLogger(__name__)

CASES = ("small", "cyclic", "latent", "full")
BASIS_PREFIX = {"gauss": "gaussian", "sigm": "sigmoidal", "poly": "polynomial"}

# Reference README "Tolerances": training quantities 1e-12; exact EKF runs in the literal
# mode 1e-9 / 1e-8 / 1e-7 by case; a symmetric/Joseph/observed-rows update agrees to about 1e-5
# (phase ~1e-6); the memo-cached runs 1e-7 with an exact emulation of the memo (MemoBasis).
TOLERANCES = {
    "train": 1e-12,
    "reference": {"small": 1e-9, "cyclic": 1e-9, "latent": 1e-8, "full": 1e-7},
    "robust": 1e-5,
    "robust_phase": 1e-5,
    "cached": 1e-7,
    # robust mode against a memo-cached run: its ~1e-7 phase differences move some generation
    # phases across a 1e-4 memo bucket, which changes those basis vectors by up to ~1e-4
    "robust_cached_traj": 1e-3,
}


class MemoBasis:
    """Emulation of the reference library's basis-value memo, for comparing with its
    ``*_cached`` runs only (our engine never caches). Values are memoised per phase under the
    key ``int(x * 1e4) / 1e4``; a hit returns the vector of the *first* phase with that key.
    Derivatives are exact. Duck-types :class:`~regen_bench.bip.basis.BasisModel`; the
    per-phase loop is acceptable here because this is an oracle, not the engine.
    """

    def __init__(self, basis, cache: dict | None = None):
        self.basis = basis
        self.cache = {} if cache is None else dict(cache)

    def __getattr__(self, name):
        return getattr(self.basis, name)

    def snapshot(self) -> "MemoBasis":
        """A copy with its own cache (the reference's ``deepcopy`` of the filter)."""
        return MemoBasis(self.basis, self.cache)

    def _value(self, x: float) -> np.ndarray:
        key = int(x * 1e4) / 1e4
        v = self.cache.get(key)
        if v is None:
            v = self.cache[key] = self.basis.values(x)[0]
        return v

    def values(self, phases) -> np.ndarray:
        """``(n,)`` -> ``(n, B)`` through the memo."""
        return np.stack([self._value(float(x)) for x in np.atleast_1d(np.asarray(phases, dtype=float))])

    def derivatives(self, phases) -> np.ndarray:
        """Exact (never memoised), ``(n, B)``."""
        return self.basis.derivatives(phases)

    def evaluate(self, phase: float):
        """``((B,), (B,))``: memoised values, exact derivatives."""
        return self._value(float(phase)), self.basis.derivatives(phase)[0]

    def project(self, phases, weights) -> np.ndarray:
        """``(n,)``, ``(D * B,)`` -> ``(n, D)`` through the memo."""
        return self.values(phases) @ np.asarray(weights, dtype=float).reshape(-1, self.basis.n_basis).T


def rel_error(ours, ref, absolute: bool = False) -> float:
    """``max|ours - ref| / max|ref|`` (NaN entries of ``ref`` skipped); absolute if asked."""
    ours, ref = np.asarray(ours, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if ours.shape != ref.shape:
        raise ValueError(f"shape mismatch: ours {ours.shape}, reference {ref.shape}")
    ok = np.isfinite(ref)
    diff = np.max(np.abs(ours[ok] - ref[ok])) if ok.any() else 0.0
    if absolute:
        return float(diff)
    scale = np.max(np.abs(ref[ok])) if ok.any() else 0.0
    return float(diff / scale) if scale > 0 else float(diff)


def load_case(ref_dir, case: str) -> tuple[dict, dict]:
    """``(inputs, outputs)`` dicts of arrays of one reference case."""
    ref_dir = Path(ref_dir)
    files = [ref_dir / f"inputs_{case}.npz", ref_dir / f"outputs_{case}.npz"]
    for f in files:
        if not f.is_file():
            raise FileNotFoundError(f"reference file not found: {f}")
    out = []
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            out.append({k: z[k] for k in z.files})
    return out[0], out[1]


def reference_demos(inputs: dict) -> list[np.ndarray]:
    """Demonstrations as a list of ``(T_i, D)`` arrays."""
    data, off = inputs["demo_data"], inputs["demo_offsets"]
    return [np.ascontiguousarray(data[:, a:b].T) for a, b in zip(off[:-1], off[1:])]


def _basis_from_outputs(out: dict, variant: str):
    kind = BASIS_PREFIX[str(out[f"ekf_{variant}_basis_type"])]
    scale = float(out[f"ekf_{variant}_basis_scale"])
    return make_basis(kind, int(out[f"ekf_{variant}_basis_degree"]), None if np.isnan(scale) else scale)


def _rec(case, mode, quantity, err, tol):
    return {"case": case, "mode": mode, "quantity": quantity, "max_rel_error": float(err),
            "tolerance": float(tol), "ok": bool(err <= tol)}


def compare_training(inputs: dict, out: dict, case: str) -> tuple[list[dict], dict]:
    """Training-side quantities for every basis of a case. Returns ``(records, primitives)``."""
    demos = reference_demos(inputs)
    test = np.ascontiguousarray(inputs["test_full"].T)
    tol = TOLERANCES["train"]
    recs, prims = [], {}
    for b in ("gauss", "sigm", "poly"):
        if f"{b}_weights" not in out:
            continue
        basis = _basis_from_outputs(out, b)
        prim = fit_primitive(demos, basis, cyclic=bool(out.get(f"ekf_{b}_cyclical", False)))
        prims[b] = prim
        grid = out[f"{b}_grid"]
        q = {
            "phi": (basis.values(grid).T, out[f"{b}_phi"]),
            "dphi": (basis.derivatives(grid).T, out[f"{b}_dphi"]),
            "weights": (prim.weights, out[f"{b}_weights"]),
            "test_weights": (fit_weights(test, basis), out[f"{b}_test_weights"]),
            "mean_traj": (prim.mean_trajectory(100).T, out[f"{b}_mean_traj"]),
            "approx_test_traj": (prim.approximate_trajectory(test, 100).T, out[f"{b}_approx_test_traj"]),
            "phase_velocity_mean": (prim.phase_velocity_mean, out[f"{b}_phase_velocity_mean"]),
            "phase_velocity_var": (prim.phase_velocity_var, out[f"{b}_phase_velocity_var"]),
            "obs_noise_mse": (prim.noise, out[f"ekf_{b}_obs_noise_mse"]),
            "prior_mean": (prim.mean, out[f"ekf_{b}_prior_mean"]),
        }
        if f"ekf_{b}_prior_cov" in out:
            q["prior_cov"] = (prim.cov, out[f"ekf_{b}_prior_cov"])
        else:
            q["prior_cov_diag"] = (np.diag(prim.cov), out[f"ekf_{b}_prior_cov_diag"])
        if f"{b}_prob_mean" in out:
            mean, lower, upper = prim.probability_distribution(100)
            q.update(prob_mean=(mean.T, out[f"{b}_prob_mean"]), prob_lower=(lower.T, out[f"{b}_prob_lower"]),
                     prob_upper=(upper.T, out[f"{b}_prob_upper"]))
        for name, (ours, ref) in q.items():
            recs.append(_rec(case, "train", f"{b}_{name}", rel_error(ours, ref), tol))
    return recs, prims


def compare_selection(inputs: dict, out: dict, case: str) -> list[dict]:
    """AIC/BIC/MSE of the reference's 21-model selection grid (small case)."""
    if "sel_aic" not in out:
        return []
    demos = reference_demos(inputs)
    cands = [(BASIS_PREFIX[str(t)], int(d), None if np.isnan(s) else float(s))
             for t, d, s in zip(out["sel_model_type"], out["sel_degree"], out["sel_scale"])]
    tol = TOLERANCES["train"]
    recs = []
    for crit in ("aic", "bic"):
        best, table = select_basis(demos, cands, criterion=crit, error_var=float(out["sel_error_std"]),
                                   penalty=float(out["sel_addtl_model_penalty"]), end=float(out["sel_basis_end_phase"]))
        recs.append(_rec(case, "train", f"sel_{crit}", rel_error([getattr(r, crit) for r in table], out[f"sel_{crit}"]), tol))
        idx = int(np.argmin([getattr(r, crit) for r in table]))
        recs.append(_rec(case, "train", f"sel_best_{crit}_index", abs(idx - int(out[f"sel_best_{crit}_index"])), 0))
    recs.append(_rec(case, "train", "sel_mse", rel_error(np.stack([r.mse for r in table]), out["sel_mse"]), tol))
    return recs


def run_filter(prim: Primitive, inputs: dict, out: dict, variant: str, mode: str, impl: str = "auto") -> dict:
    """Run our filter on the reference's test observations. Returns arrays keyed like the
    reference (DOFs x time where the reference is)."""
    v = f"ekf_{variant}"
    gen_basis = prim.basis
    if variant.endswith("cached"):
        # the reference's order: fit + noise estimation fill the primitive's memo, the filter
        # gets a snapshot of it, then get_mean_trajectory and generation keep filling the original
        gen_basis = MemoBasis(prim.basis)
        memo_prim = fit_primitive(reference_demos(inputs), gen_basis, cyclic=prim.cyclic)
        prim = dataclasses.replace(memo_prim, basis=gen_basis.snapshot())
        gen_basis.values(np.linspace(0.0, 1.0, 100))
    filt = BipFilter(prim, observed_dofs=out[f"{v}_active_dofs"], mode=mode, impl=impl,
                     process_var=float(out[f"{v}_proc_var"]), time_delta=float(out[f"{v}_time_delta"]),
                     phase_var=float(out[f"{v}_initial_phase_var"][0]),
                     controlled_noise=float(np.diag(out[f"{v}_obs_noise"])[inputs["controlled_dofs"][0]]),
                     cyclic=bool(out[f"{v}_cyclical"]))
    ns, la = int(out[f"{v}_num_samples"]), float(out[f"{v}_phase_lookahead"])
    cov_steps = set(int(s) for s in out.get(f"{v}_state_cov_steps", []))
    res = {"phase": [], "state_mean": [], "state_cov_diag": [], "state_cov_phase_rows": [], "state_cov": [],
           "traj": [], "traj_domain": [], "meas_model": [], "initial_state_mean": filt.state_mean}
    obs = inputs["test_partial"]
    for t in range(obs.shape[1]):
        filt.step(obs[:, t])
        cov = filt.state_covariance()
        res["phase"].append(filt.phase)
        res["state_mean"].append(filt.state_mean)
        res["state_cov_diag"].append(np.diag(cov))
        res["state_cov_phase_rows"].append(cov[:2])
        if t in cov_steps:
            res["state_cov"].append(cov)
        res["meas_model"].append(filt.last_jacobian())
        dom = filt.generation_domain(ns, la)
        res["traj"].append(gen_basis.project(dom, filt.weight_mean).T)
        res["traj_domain"].append(dom)
    return {k: np.asarray(a) for k, a in res.items()}


def compare_filter(prim: Primitive, inputs: dict, out: dict, case: str, variant: str, mode: str,
                   impl: str = "auto") -> list[dict]:
    """Per-step phase, state mean, covariance and trajectories of one EKF run and mode."""
    if mode == "reference" and variant.endswith("cached"):
        tol = tol_phase = TOLERANCES["cached"]
        label = mode
    elif mode == "reference":
        tol = tol_phase = TOLERANCES["reference"][case]
        label = mode
    else:
        tol, tol_phase, label = TOLERANCES["robust"], TOLERANCES["robust_phase"], mode
    ours = run_filter(prim, inputs, out, variant, mode, impl)
    v = f"ekf_{variant}"
    recs = []
    for q in ("initial_state_mean", "phase", "state_mean", "state_cov_diag", "state_cov_phase_rows", "state_cov",
              "meas_model", "traj", "traj_domain"):
        if f"{v}_{q}" not in out or (q == "state_cov" and ours[q].size == 0):
            continue
        absolute = q in ("phase", "traj_domain")
        err = rel_error(ours[q], out[f"{v}_{q}"], absolute=absolute)
        tol_q = tol_phase if absolute else tol
        if mode == "robust" and variant.endswith("cached") and q == "traj":
            tol_q = TOLERANCES["robust_cached_traj"]
        recs.append(_rec(case, label, f"{variant}_{q}", err, tol_q))
    return recs


def filter_variants(out: dict) -> list[str]:
    """EKF runs present in an outputs dict, e.g. ``["gauss", "gauss_cached", ...]``."""
    return sorted({k[4:-len("_phase")] for k in out if k.startswith("ekf_") and k.endswith("_phase")
                   and not k.endswith("_initial_phase")})


def compare_all(ref_dir, cases=CASES, modes=("reference", "robust")) -> list[dict]:
    """Every case, mode and compared quantity -> list of records
    ``{"case", "mode", "quantity", "max_rel_error", "tolerance", "ok"}``."""
    recs = []
    for case in cases:
        inputs, out = load_case(ref_dir, case)
        tr, prims = compare_training(inputs, out, case)
        recs += tr + compare_selection(inputs, out, case)
        for variant in filter_variants(out):
            prim = prims[variant.split("_")[0]]
            for mode in modes:
                recs += compare_filter(prim, inputs, out, case, variant, mode)
    bad = [r for r in recs if not r["ok"]]
    log.info("reference comparison: %d quantities, %d outside tolerance", len(recs), len(bad))
    return recs
