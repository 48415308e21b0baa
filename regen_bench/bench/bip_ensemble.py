"""EnKF / PF timings at the stored reference cases' sizes, against the reference library's own
(``ensemble/timings_ensemble.csv``), and the robust-vs-reference and EnKF-vs-EKF distances.

Part of ``python -m regen_bench.bench bip --reference DIR``. The measured quantity is the
reference's: one observation step plus the 50-sample trajectory, per call, median over the
steps of the best of ``trials`` fresh filters.
"""
from __future__ import annotations

import csv
import logging
import time
from pathlib import Path

import numpy as np

__all__ = ["reference_case_timings", "load_ensemble_timings", "mode_distances"]

log = logging.getLogger(__name__)


def load_ensemble_timings(ref_dir: Path) -> dict:
    """``{(case, variant): median_s}`` of the reference's default (memoised-basis) runs."""
    path = Path(ref_dir) / "ensemble" / "timings_ensemble.csv"
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        return {(r["case"], r["filter"]): float(r["median_s"]) for r in csv.DictReader(f) if r["basis"] == "cached"}


def _time_variant(prim, inputs, stats, variant: str, mode: str, trials: int, steps: int) -> np.ndarray:
    from regen_bench.bip.golden_ensemble import make_variant_filter

    obs = np.ascontiguousarray(inputs["test_partial"].T)[:, np.asarray(stats["active_dofs"])]
    ctl = np.asarray(stats["controlled_dofs"])
    ns = int(stats["num_samples"])
    best = None
    for trial in range(trials):
        filt = make_variant_filter(prim, stats, variant, mode, trial)
        ts = []
        for t in range(min(steps + 3, obs.shape[0])):
            t0 = time.perf_counter()
            filt.step(obs[t])
            filt.generate(ns, dofs=ctl)
            ts.append(time.perf_counter() - t0)
        ts = np.asarray(ts[3:])  # the reference drops the first 3 steps too
        if best is None or np.median(ts) < np.median(best):
            best = ts
    return best


def reference_case_timings(ref_dir, steps: int = 40, trials: int = 5) -> list[dict]:
    """Rows ``{impl, case, variant, mode, members, dofs, median_s, p90_s, reference_s, speedup}``."""
    from regen_bench.bip.golden_ensemble import ENSEMBLE_CASES, VARIANTS, load_ensemble_case, reference_primitive

    ref = load_ensemble_timings(ref_dir)
    rows = []
    for case in ENSEMBLE_CASES:
        inputs, _, stats = load_ensemble_case(ref_dir, case)
        prim = reference_primitive(inputs, stats)
        for variant, (kind, _, size) in VARIANTS.items():
            for mode in ("robust", "reference"):
                ts = _time_variant(prim, inputs, stats, variant, mode, trials, steps)
                theirs = ref.get((case, variant))
                med = float(np.median(ts))
                rows.append({"impl": kind, "case": case, "variant": variant, "mode": mode,
                             "members": int(size or prim.n_demos), "dofs": prim.n_dofs, "median_s": med,
                             "p90_s": float(np.percentile(ts, 90)), "reference_s": theirs,
                             "speedup": None if theirs is None else theirs / med})
                log.info("%-6s %-13s %-9s E=%3d ours %.3e s  intprim %s  %s", case, variant, mode,
                         rows[-1]["members"], med, "-" if theirs is None else f"{theirs:.3e} s",
                         "" if theirs is None else f"{theirs / med:.1f}x faster")
    return rows


def mode_distances(ref_dir, seeds: int = 200) -> list[dict]:
    """Robust minus reference mode (mean over seeds), and each mode's EnKF/PF minus the EKF
    golden phase, per case and variant: ``{case, variant, max_phase_robust_vs_reference,
    max_phase_vs_ekf_<mode>, final_weights_rel_robust_vs_reference}``."""
    from regen_bench.bip.golden_ensemble import ENSEMBLE_CASES, VARIANTS, load_ensemble_case, reference_primitive
    from regen_bench.bip.golden_ensemble import run_seeds

    rows = []
    for case in ENSEMBLE_CASES:
        inputs, outputs, stats = load_ensemble_case(ref_dir, case)
        prim = reference_primitive(inputs, stats)
        key = "phase_unwrapped" if case == "cyclic" else "phase"
        ekf = np.asarray(outputs["ekf_gauss_phase"], dtype=float)
        if case == "cyclic":
            ekf = np.asarray(stats["ekf_phase_unwrapped"], dtype=float)
        for variant in VARIANTS:
            runs = {m: run_seeds(prim, inputs, stats, variant, m, range(seeds)) for m in ("robust", "reference")}
            ph = {m: r[key].mean(axis=0) for m, r in runs.items()}
            fw = {m: r["final_weights"].mean(axis=0) for m, r in runs.items()}
            rows.append({"case": case, "variant": variant,
                         "max_phase_robust_vs_reference": float(np.max(np.abs(ph["robust"] - ph["reference"]))),
                         "max_phase_vs_ekf_robust": float(np.max(np.abs(ph["robust"] - ekf))),
                         "max_phase_vs_ekf_reference": float(np.max(np.abs(ph["reference"] - ekf))),
                         "final_weights_rel_robust_vs_reference": float(
                             np.linalg.norm(fw["robust"] - fw["reference"]) / np.linalg.norm(fw["reference"]))})
            log.info("%s", rows[-1])
    return rows
