"""Where the method axes enter a cell (:mod:`regen_bench.cell`): the linear recogniser, the
generators' training stages and the evaluation of a non-BIP generator.

The Table 4.3 rows come from the same :func:`~regen_bench.evaluation.cell_metrics.network_rows`
as the networks', the Table 4.4 rows from the same
:func:`~regen_bench.evaluation.evaluate.evaluate_pipeline` as the BIP library's (through
:class:`~regen_bench.methods.pipeline.MethodPipeline`), so records of every method have one format.
"""

from __future__ import annotations

import logging

from regen_bench.methods.registry import GENERATOR_STAGES, GeneratorContext, make_generator

__all__ = ["linear_perception", "run_generator_stages", "evaluate_generator_seed"]

log = logging.getLogger("regen_bench")


def linear_perception(prep):
    """``recognizer=linear``: the causal logistic regression fitted on the training split, as a perception."""
    from regen_bench.methods.recognizers.linear import LinearPerception, LinearRecognizer

    rec = LinearRecognizer(len(prep.class_names), prep.fps)
    rec.fit(prep, list(prep.train_idx))
    return LinearPerception(rec)


def run_generator_stages(cache, spec, prep, data_key: str, storage, stages: list) -> dict:
    """The cached training stages of the cell's generator -> ``{role: (models, search meta, hit)}``;
    appends their rows to ``stages``."""
    from regen_bench.stages import load_search

    out = {}
    for role, runner in GENERATOR_STAGES.get(spec.generator_name, {}).items():
        hit, key = runner(cache, spec, prep, data_key, storage)
        models, meta = load_search(hit)
        out[role] = (models, meta, hit)
        stages.append({"stage": role, "key": key, "reused": bool(hit.reused),
                       "seconds": float(hit.meta.get("seconds", 0.0)), "wall_seconds": float(hit.seconds)})
    return out


def evaluate_generator_seed(spec, s: int, perception, nets: dict, prep, searches: dict, rows: dict):
    """Tables 4.3 and 4.4 of refit seed ``s`` with the cell's generator; returns the NN generations."""
    from regen_bench.cell import classification_recording_rows
    from regen_bench.evaluation.cell_metrics import network_rows, phase_trace_rows, pipeline_rows
    from regen_bench.evaluation.evaluate import evaluate_pipeline
    from regen_bench.methods.pipeline import MethodPipeline
    from regen_bench.pipeline import GateConfig
    from regen_bench.stages import derive_seed

    trained = {role: searches[role][0][s] for role in GENERATOR_STAGES.get(spec.generator_name, {})}
    ctx = GeneratorContext(config=dict(spec.generator), gate=GateConfig(**{k: float(v) for k, v in spec.gate.items()}),
                           seed=derive_seed(spec.seed, "generator", s), trained=trained)
    generator = make_generator(ctx)
    if not trained:  # a stage-trained generator arrives fitted
        generator.fit(prep, list(prep.train_idx))
    pipe = MethodPipeline(perception, generator, prep.class_names, prep.norm_observed, prep.norm_controlled)
    test = list(prep.test_idx)
    for name, part in network_rows(spec, s, perception, nets, prep, test).items():  # Table 4.3
        rows[name].extend(part)
    results, generated = evaluate_pipeline(
        pipe, observed=[prep.observed[i] for i in test], controlled=[prep.controlled[i] for i in test],
        controlled_m=[prep.raw_controlled[i] for i in test], observed_m=[prep.raw_observed[i] for i in test],
        targets=[prep.targets[i] for i in test], fps=prep.fps, controlled_unit=prep.controlled_unit)
    # Table 4.4 (optimal and NN classification), per-recording values and phase traces as for the BIP
    metric_rows, recording_rows = pipeline_rows(spec, s, results, test)
    rows["metrics"].extend(metric_rows)
    rows["per_recording"].extend(recording_rows + classification_recording_rows(spec, s, perception, prep, test))
    rows["phase_trace"].extend(phase_trace_rows(spec, s, results, prep, test))
    log.info("%s seed %d: generator %s, MSE %.4f (NN), %.4f (optimal)", spec.cell, s, spec.generator_name,
             results["nn"]["bip_mse"], results["optimal"]["bip_mse"])
    return generated["nn"]
