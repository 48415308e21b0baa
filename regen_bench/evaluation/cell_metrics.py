"""A cell's evaluation on its test split as tidy metric rows (no Hydra here).

Network metrics (thesis Table 4.3) are computed per refit seed; pipeline
metrics under optimal classification (Table 4.4) are a cached stage keyed by
the BIP library, because they read only the library, the gate and the test data.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["metric_row", "network_rows", "evaluate_pipeline_cached"]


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
        xs = [prep.observed[i] for i in test] + [prep.controlled[i] for i in test]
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
                targets=[prep.targets[i] for i in test], fps=prep.fps, controlled_unit=prep.controlled_unit)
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
