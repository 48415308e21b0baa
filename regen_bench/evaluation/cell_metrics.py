"""A cell's evaluation on its test split as tidy metric rows (no Hydra here).

Network metrics (thesis Table 4.3) are computed per refit seed; pipeline
metrics under optimal classification (Table 4.4) are a cached stage keyed by
the BIP library, because they read only the library, the gate and the test data.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["metric_row", "network_rows", "evaluate_pipeline_cached", "pipeline_rows", "trajectory_baseline_rows",
           "baseline_median_rows", "phase_trace_rows", "PER_RECORDING_METRICS"]

#: the per-recording values of a classification mode (``per_recording.csv``'s ``metric``)
PER_RECORDING_METRICS = ("bip_mse", "phase_mae", "locked")


def metric_row(spec, seed: int, table: str, mode: str, metric: str, value) -> dict:
    """One row of metrics.csv (columns ``tracking.records.METRIC_COLUMNS``)."""
    return {"cell": spec.cell, "data": spec.data["name"], "segmentation": spec.segmentation_name,
            "model": spec.model_name, "seed": seed, "table": table, "classification": mode,
            "metric": metric, "value": float(value) if value is not None else float("nan")}


def network_rows(spec, seed: int, perception, nets: dict, prep, test) -> dict:
    """Table 4.3 on the test split: ``{"metrics", "per_class", "confusion"}`` row lists of one seed."""
    from regen_bench.evaluation.evaluate import evaluate_networks
    from regen_bench.nets import SequenceSet, evaluate_rwae

    probs = [perception.run(prep.observed[i])[1] for i in test]
    recon = float("nan")
    if "rwae" in nets:
        xs = [perception.network_input(x) for x in [prep.observed[i] for i in test] + [prep.controlled[i] for i in test]]
        ys = [prep.targets[i] for i in test] * 2
        agents = [0] * len(test) + [1] * len(test)  # an agent-specific RWAE reconstructs each agent's own DOFs
        recon = float(evaluate_rwae(nets["rwae"], SequenceSet.from_sequences(xs, ys, agents))["recon_mse"])
    net_m, cm, scores = evaluate_networks(probs, [prep.targets[i] for i in test], prep.class_names, recon)
    rows = {"metrics": [metric_row(spec, seed, "4.3", "nn", m, v) for m, v in net_m.items()],
            "per_class": [], "confusion": []}
    for k, name in enumerate(prep.class_names):
        rows["per_class"].append({"cell": spec.cell, "seed": seed, "class": name,
                                  "precision": scores["precision"][k], "recall": scores["recall"][k],
                                  "f1": scores["f1"][k], "support": scores["support"][k]})
        for j, pname in enumerate(prep.class_names):
            rows["confusion"].append({"cell": spec.cell, "seed": seed, "true": name, "pred": pname,
                                      "value": cm[k, j]})
    return rows


def evaluate_pipeline_cached(cache, spec, pipe, prep, test, lkey: str, stages: list, seed: int):
    """NN metrics are computed per cell; optimal-classification metrics are a stage keyed by the library.

    Appends the ``optimal`` stage to ``stages``; returns ``(results, generated)`` of
    :func:`~regen_bench.evaluation.evaluate.evaluate_pipeline`.
    """
    from regen_bench.cache import load_json, save_json, stage_key
    from regen_bench.evaluation.evaluate import evaluate_pipeline
    from regen_bench.stages import STAGE_VERSIONS

    args = dict(observed=[prep.observed[i] for i in test], controlled=[prep.controlled[i] for i in test],
                controlled_m=[prep.raw_controlled[i] for i in test],
                observed_m=[prep.raw_observed[i] for i in test],
                targets=[prep.targets[i] for i in test], fps=prep.fps, controlled_unit=prep.controlled_unit,
                segments=[prep.segments[i] for i in test], class_cyclic=prep.class_cyclic)
    okey = stage_key("optimal", STAGE_VERSIONS["optimal"], {"gate": spec.gate, "level": spec.level},
                     inputs={"library": lkey}, fingerprint=lkey, seed=spec.seed)
    cached = cache.lookup("optimal", okey)  # None with caching off: then both modes are computed
    results, generated = evaluate_pipeline(pipe, **args, modes=("nn",) if cached else ("optimal", "nn"))

    def compute(directory: Path):
        if "optimal" not in results:  # the artifact vanished between the lookup and now
            results["optimal"] = evaluate_pipeline(pipe, **args, stream=False, modes=("optimal",))[0]["optimal"]
        save_json(directory / "optimal.json", results["optimal"])
        return {}

    hit = cache.get_or_compute("optimal", okey, compute)
    results["optimal"] = load_json(Path(hit.path) / "optimal.json")
    stages.append({"stage": "optimal", "key": okey, "reused": bool(hit.reused), "seed": seed,
                   "seconds": float(hit.meta.get("seconds", 0.0)), "wall_seconds": float(hit.seconds)})
    return results, generated


def _recording_row(spec, seed: int, mode: str, recording: int, metric: str, value) -> dict:
    """One row of per_recording.csv (``cell, seed, fold, classification, recording, metric, value``)."""
    return {"cell": spec.cell, "seed": int(seed), "fold": 0, "classification": mode, "recording": int(recording),
            "metric": metric, "value": float("nan") if value is None else float(value)}


def pipeline_rows(spec, seed: int, results: dict, test) -> tuple[list[dict], list[dict]]:
    """Table 4.4 metric rows and per-recording rows of :func:`evaluate_pipeline_cached`'s results
    (``{mode: metrics}``; ``metrics["per_recording"]`` one value per test recording ``test``).
    An optimal entry cached before per-recording values existed gives metric rows only."""
    metrics, per_rec = [], []
    for mode, mets in results.items():
        metrics += [metric_row(spec, seed, "4.4", mode, m, v) for m, v in mets.items()
                    if m not in ("per_recording", "phases")]
        for metric, values in (mets.get("per_recording") or {}).items():
            per_rec += [_recording_row(spec, seed, mode, r, metric, v) for r, v in zip(test, values)]
    return metrics, per_rec


def trajectory_baseline_rows(spec, prep, test) -> list[dict]:
    """Per-recording controlled-agent MSE of the ``hold`` and ``class_mean`` baselines (seed 0:
    they do not depend on the refit seed), the same predictions as
    :func:`~regen_bench.evaluation.baselines.compute_baselines`."""
    import numpy as np

    from regen_bench.evaluation.baselines import class_mean_trajectories, hold_predictions, oracle_mean_predictions

    means = class_mean_trajectories(prep.segments, prep.controlled, list(prep.train_idx), len(prep.class_names))
    rows = []
    for i in test:
        truth = prep.controlled[i]
        preds = {"hold": hold_predictions(truth),
                 "class_mean": oracle_mean_predictions(prep.segments[i], means, len(prep.targets[i]))}
        rows += [_recording_row(spec, 0, name, i, "bip_mse", np.mean((p - truth) ** 2)) for name, p in preds.items()]
    return rows


def baseline_median_rows(spec, recording_rows: list[dict]) -> list[dict]:
    """Table 4.4 rows ``hold_mse_median`` / ``mean_mse_median`` (beside each classification mode,
    like the other baseline rows) from :func:`trajectory_baseline_rows`."""
    import numpy as np

    out = []
    for name, metric in (("hold", "hold_mse_median"), ("class_mean", "mean_mse_median")):
        values = [r["value"] for r in recording_rows if r["classification"] == name and r["metric"] == "bip_mse"]
        if values:
            out += [metric_row(spec, 0, "4.4", mode, metric, float(np.median(values))) for mode in ("optimal", "nn")]
    return out


def phase_trace_rows(spec, seed: int, results: dict, prep, test) -> list[dict]:
    """phase_trace.csv rows ``cell, seed, classification, recording, t, phase, truth``: the
    estimated (NaN: no inference) and the true phase (:func:`~regen_bench.evaluation.phase.true_phases`)
    of every step of every test recording, per classification mode (the report's phase figure)."""
    from regen_bench.evaluation.phase import true_phases

    rows = []
    for mode, mets in results.items():
        for i, est in zip(test, mets.get("phases") or []):
            truth = true_phases(prep.segments[i], len(est))
            rows += [{"cell": spec.cell, "seed": int(seed), "classification": mode, "recording": int(i), "t": t,
                      "phase": float("nan") if e is None else float(e), "truth": float(truth[t])}
                     for t, e in enumerate(est)]
    return rows
