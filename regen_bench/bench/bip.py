"""BIP conditioning benchmark: ``python -m regen_bench.bench bip [--json] [--reference DIR]``.

Per-observation cost (one ``step`` plus one generated sample, the reference's
``num_samples = 1`` measurement) of our engine (``impl="regen"``: robust mode, factored
covariance) and of the plain dense implementation (``impl="dense"``: the same equations on the
full ``S x S`` covariance) in the same run, over DOFs x bases x demonstration counts. The first
half of the DOFs is observed. Writes ``bip_timings.csv`` and ``bip_timings.png`` (log-log) to
``--out`` and logs the ratios (dense / regen, reference / regen when
``timings_1thread.csv`` is available). BLAS is limited to ``--threads`` threads (default 1) by
re-running in a child process with the thread variables set.
"""
from __future__ import annotations

import argparse
import csv
import json
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

_GUARD = "REGEN_BENCH_BLAS_THREADS"
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")
DEFAULT_REFERENCE = Path("..") / "shared" / "reference" / "intprim"


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m regen_bench.bench bip", description=__doc__.splitlines()[0])
    p.add_argument("--dofs", type=int, nargs="+", default=[4, 8, 16, 32, 64, 90, 128])
    p.add_argument("--bases", type=int, nargs="+", default=[8, 12])
    p.add_argument("--demos", type=int, nargs="+", default=[25, 100])
    p.add_argument("--steps", type=int, default=40, help="timed steps per trial")
    p.add_argument("--warmup", type=int, default=5)
    p.add_argument("--trials", type=int, default=5, help="fresh filters per configuration; lowest median kept")
    p.add_argument("--impls", nargs="+", default=["regen", "dense", "enkf", "pf"],
                   choices=["regen", "dense", "enkf", "pf"])
    p.add_argument("--members", type=int, nargs="+", default=[25, 200],
                   help="ensemble members / particles of the enkf and pf rows (drawn from the prior)")
    p.add_argument("--threads", type=int, default=1, help="BLAS threads (0: leave as is)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("sweeps") / "bench")
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    p.add_argument("--reference", type=Path, default=None,
                   help="reference folder: also compare every case/mode/quantity with it")
    p.add_argument("--distances", type=int, default=0, metavar="SEEDS",
                   help="with --reference: also the EnKF/PF robust-vs-reference and vs-EKF phase distances "
                        "over SEEDS seeds per case and variant")
    p.add_argument("--no-plot", action="store_true")
    return p.parse_args(argv)


def synthetic_demos(n_dofs: int, n_demos: int, rng: np.random.Generator, lengths=(40, 71)):
    """Smooth correlated two-agent curves like the reference's latent/full generator.

    Returns ``(demos, test)``: a list of ``(T_i, n_dofs)`` arrays and one ``(60, n_dofs)``.
    """
    amp = rng.uniform(0.5, 1.5, (n_dofs, 3))
    freq = rng.uniform(0.5, 2.0, (n_dofs, 3))
    phs = rng.uniform(0.0, 2 * np.pi, (n_dofs, 3))
    load = rng.normal(0.0, 0.3, (n_dofs, 3))

    def curve(t_len):
        p = np.linspace(0.0, 1.0, t_len)
        u = p + rng.uniform(-0.15, 0.15) * np.sin(np.pi * p) / np.pi
        a, z = 1.0 + 0.15 * rng.standard_normal(), rng.standard_normal(3)
        y = a * np.einsum("dk,tdk->td", amp, np.sin(2 * np.pi * freq * u[:, None, None] + phs)) / 3.0
        return y + load @ z + 0.01 * rng.standard_normal((t_len, n_dofs))

    demos = [curve(int(t)) for t in rng.integers(lengths[0], lengths[1], n_demos)]
    return demos, curve(60)


def time_filter(filt, test: np.ndarray, warmup: int, steps: int) -> np.ndarray:
    """Seconds per observation (step + one generated sample) -> ``(steps,)``."""
    obs = np.ascontiguousarray(test[:, filt.observed_dofs])
    out = np.empty(steps)
    for t in range(warmup + steps):
        y = obs[t % obs.shape[0]]
        t0 = time.perf_counter()
        filt.step(y)
        filt.generate(1)
        dt = time.perf_counter() - t0
        if t >= warmup:
            out[t - warmup] = dt
    return out


def run_timings(args) -> list[dict]:
    from regen_bench.bip import fit_primitive, make_basis

    rows = []
    for n_demos in args.demos:
        for b in args.bases:
            for d in args.dofs:
                rng = np.random.default_rng([args.seed, d, b, n_demos])
                demos, test = synthetic_demos(d, n_demos, rng)
                prim = fit_primitive(demos, make_basis("gaussian", b, 0.02 if b <= 8 else 0.01))
                for impl, members in [(i, e) for i in args.impls
                                      for e in ((0,) if i in ("regen", "dense") else args.members)]:
                    best = None
                    for trial in range(args.trials):
                        filt = _make(impl, prim, d, members, trial)
                        ts = time_filter(filt, test, args.warmup, args.steps)
                        if best is None or np.median(ts) < np.median(best):
                            best = ts
                    rows.append({"impl": impl, "members": members, "dofs": d, "observed_dofs": d // 2, "basis": b,
                                 "demos": n_demos, "state_dim": 2 + d * b, "median_s": float(np.median(best)),
                                 "p99_s": float(np.percentile(best, 99)), "steps": int(best.size)})
                    log.info("%-5s E=%3d D=%3d B=%2d N=%3d S=%5d median %.3e s  p99 %.3e s", impl, members, d, b,
                             n_demos, 2 + d * b, rows[-1]["median_s"], rows[-1]["p99_s"])
    return rows


def _make(impl: str, prim, d: int, members: int, trial: int):
    """A fresh robust-mode filter of ``impl``; enkf/pf members drawn from the prior."""
    from regen_bench.bip import BipFilter, EnsembleFilter, ParticleFilter

    if impl in ("regen", "dense"):
        return BipFilter(prim, observed_dofs=np.arange(d // 2), mode="robust",
                         impl="factored" if impl == "regen" else "dense")
    cls = EnsembleFilter if impl == "enkf" else ParticleFilter
    return cls(prim, observed_dofs=np.arange(d // 2), mode="robust", n_members=members, init="prior", seed=trial)


def load_reference_timings(ref_dir: Path | None) -> dict:
    """``{(dofs, basis): median_s}`` from ``timings_1thread.csv`` (num_samples = 1 rows)."""
    path = (ref_dir if ref_dir is not None else DEFAULT_REFERENCE) / "timings_1thread.csv"
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        return {(int(r["dofs"]), int(r["basis_degree"])): float(r["median_s"])
                for r in csv.DictReader(f) if int(r["num_samples"]) == 1}


def log_ratios(rows: list[dict], ref: dict) -> None:
    by = {(r["impl"], r["dofs"], r["basis"], r["demos"]): r["median_s"] for r in rows if r["members"] == 0}
    for r in rows:
        if r["impl"] in ("enkf", "pf") and ("regen", r["dofs"], r["basis"], r["demos"]) in by:
            ekf = by[("regen", r["dofs"], r["basis"], r["demos"])]
            log.info("D=%3d B=%2d N=%3d %-4s E=%3d %.3e s = %.2fx the factored EKF step, %.2e s per member",
                     r["dofs"], r["basis"], r["demos"], r["impl"], r["members"], r["median_s"],
                     r["median_s"] / ekf, r["median_s"] / r["members"])
    for (impl, d, b, n), med in sorted(by.items()):
        if impl != "regen":
            continue
        parts = [f"D={d:3d} B={b:2d} N={n:3d} regen {med:.3e} s"]
        if ("dense", d, b, n) in by:
            parts.append(f"dense/regen {by[('dense', d, b, n)] / med:8.1f}x")
        if (d, b) in ref:
            parts.append(f"reference(1 thread, 20 demos)/regen {ref[(d, b)] / med:8.1f}x")
        log.info("  ".join(parts))


def write_outputs(rows: list[dict], ref: dict, out: Path, plot: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "bip_timings.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    log.info("wrote %s", out / "bip_timings.csv")
    if not plot:
        return
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log.warning("matplotlib not available: no plot")
        return
    fig, ax = plt.subplots(figsize=(7, 5))
    keys = sorted({(r["impl"], r["members"], r["basis"], r["demos"]) for r in rows})
    for impl, e, b, n in keys:
        sel = sorted((r["dofs"], r["median_s"]) for r in rows
                     if (r["impl"], r["members"], r["basis"], r["demos"]) == (impl, e, b, n))
        ax.plot(*zip(*sel), marker={"regen": "o", "dense": "s"}.get(impl, "^"),
                label=f"{impl}{f' E={e}' if e else ''} B={b} N={n}")
    for b in sorted({k[1] for k in ref}):
        sel = sorted((d, m) for (d, bb), m in ref.items() if bb == b)
        ax.plot(*zip(*sel), ls="--", marker="x", label=f"intprim (1 thread) B={b}")
    ax.set(xscale="log", yscale="log", xlabel="DOFs (half observed)", ylabel="median s per observation",
           title="BIP conditioning: one step + one generated sample")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "bip_timings.png", dpi=120)
    plt.close(fig)
    log.info("wrote %s", out / "bip_timings.png")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    if args.threads > 0 and os.environ.get(_GUARD) != str(args.threads):
        env = dict(os.environ, **{v: str(args.threads) for v in _THREAD_VARS}, **{_GUARD: str(args.threads)})
        return subprocess.run([sys.executable, "-m", "regen_bench.bench", "bip", *argv], env=env).returncode
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    rows = run_timings(args)
    ref = load_reference_timings(args.reference)
    log_ratios(rows, ref)
    write_outputs(rows, ref, args.out, not args.no_plot)
    result = {"timings": rows}
    if args.reference is not None:
        from regen_bench.bip.golden import compare_all

        from regen_bench.bench.bip_ensemble import reference_case_timings

        result["reference_cases"] = reference_case_timings(args.reference, args.steps, args.trials)
        if args.distances:
            from regen_bench.bench.bip_ensemble import mode_distances

            result["distances"] = mode_distances(args.reference, args.distances)
        recs = compare_all(args.reference)
        bad = [r for r in recs if not r["ok"]]
        for r in bad:
            log.error("outside tolerance: %s", r)
        log.info("reference: %d comparisons, %d outside tolerance", len(recs), len(bad))
        result["reference"] = recs
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    return 0
