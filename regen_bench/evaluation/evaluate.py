"""Evaluation of a trained cell on the test split: Table 4.3 and Table 4.4 rows.

Network metrics come from whole-sequence passes; pipeline metrics from the
batch conditioning path (:func:`run_interaction`), which uses the same
:class:`~regen_bench.pipeline.regen.Conditioner` as the streaming pipeline,
under optimal (true-label) and NN classification. The streaming pipeline is
run too, to time full steps (network + gate + BIP) as a robot would see them.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from regen_bench.evaluation.metrics import (accuracy, balanced_accuracy, confusion_matrix,
                                            cross_entropy, macro_f1, normalise_rows, per_class_scores,
                                            percentiles, rmse_in_units)
from regen_bench.evaluation.phase import phase_errors, recording_locked, true_phases
from regen_bench.pipeline.regen import ReGenPipeline

__all__ = ["InteractionRun", "run_interaction", "evaluate_networks", "evaluate_pipeline",
           "stream_interaction"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class InteractionRun:
    """Per-step results of one test interaction.

    commands: ``(T, D_c)`` normalised controlled-agent commands;
    primitives: ``(T,)`` int (-1: no inference); phases: ``(T,)`` (NaN without
    inference); bip_seconds: ``(T,)``; probs: ``(T, K)``.
    """

    commands: np.ndarray
    primitives: np.ndarray
    phases: np.ndarray
    bip_seconds: np.ndarray
    probs: np.ndarray


def run_interaction(pipeline: ReGenPipeline, observed: np.ndarray, initial_command: np.ndarray,
                    probs: np.ndarray | None = None) -> InteractionRun:
    """Batch path over one interaction.

    observed: ``(T, D_o)`` normalised observed agent; initial_command: ``(D_c,)``
    normalised pose held before the first inference; probs: ``(T, K)`` to
    override the network's classification (optimal classification), or None.
    """
    rep, nn_probs = pipeline.perception.run(observed)
    probs = nn_probs if probs is None else probs
    cond = pipeline.conditioner  # same filters as the streaming path, reset per interaction
    cond.reset(initial_command)
    T = observed.shape[0]
    commands = np.empty((T, pipeline.library_controlled_dims()))
    prims = np.full(T, -1, dtype=np.int64)
    phases = np.full(T, np.nan)
    secs = np.zeros(T)
    for t in range(T):
        _, phase, cmd, s = cond.step(rep[t], probs[t])
        commands[t] = cmd
        if phase is not None:
            prims[t], phases[t] = cond.current, phase
        secs[t] = s
    return InteractionRun(commands, prims, phases, secs, np.asarray(probs))


def stream_interaction(pipeline: ReGenPipeline, observed_m: np.ndarray, initial_command_m: np.ndarray):
    """Streaming path: ``pipeline.step`` per row of ``observed_m`` ``(T, D_o)`` metres.

    Returns (commands ``(T, D_c)`` normalised, primitives ``(T,)``, phases ``(T,)``, step seconds ``(T,)``).
    """
    pipeline.reset(initial_command_m)
    T = observed_m.shape[0]
    cmds = np.empty((T, pipeline.controlled_norm.mean.shape[0]))
    prims = np.full(T, -1, dtype=np.int64)
    phases = np.full(T, np.nan)
    secs = np.zeros(T)
    for t in range(T):
        out = pipeline.step(observed_m[t])
        cmds[t] = out.controlled_normalised
        if out.primitive is not None:
            prims[t], phases[t] = out.primitive, out.phase
        secs[t] = out.step_seconds
    return cmds, prims, phases, secs


def evaluate_networks(probs: Sequence[np.ndarray], targets: Sequence[np.ndarray],
                      class_names: Sequence[str], recon_mse: float) -> tuple[dict, np.ndarray, dict]:
    """Table 4.3 metrics from per-recording ``(T_i, K)`` probabilities and ``(T_i,)`` targets.

    Returns (metrics dict, row-normalised confusion ``(K, K)``, per-class scores).
    """
    P = np.concatenate([np.asarray(p) for p in probs])
    y = np.concatenate([np.asarray(t) for t in targets]).astype(np.int64)
    pred = P.argmax(axis=1)
    cm = confusion_matrix(pred, y, len(class_names))
    scores = per_class_scores(cm)
    metrics = {
        "cel": cross_entropy(P, y),
        "accuracy": accuracy(pred, y),
        "balanced_accuracy": balanced_accuracy(cm),
        "f1_macro": macro_f1(cm),
        "mse": float(recon_mse),
    }
    return metrics, normalise_rows(cm), scores


def evaluate_pipeline(pipeline: ReGenPipeline, observed: Sequence[np.ndarray], controlled: Sequence[np.ndarray],
                      controlled_m: Sequence[np.ndarray], observed_m: Sequence[np.ndarray],
                      targets: Sequence[np.ndarray], fps: float, stream: bool = True,
                      modes: Sequence[str] = ("optimal", "nn"), controlled_unit: str = "m",
                      segments: Sequence[Sequence] | None = None, class_cyclic: Sequence[bool] | None = None):
    """Table 4.4 metrics under optimal and NN classification.

    observed/controlled: per test recording, normalised ``(T_i, D)``;
    controlled_m/observed_m: the same in raw units (metres; the controlled agent in
    ``controlled_unit``, "rad" for joint angles: RMSE in degrees); targets: ``(T_i,)`` classes.
    The robot starts holding its own start pose, which in a human-human
    recording is the controlled person's first frame ``controlled[i][0]``: the
    only controlled-agent datum the pipeline reads (the rest serves as the
    target of the MSE). ``bip_mse_inferred`` is the MSE over the steps where a
    primitive was inferred (NaN when none was).

    Phase diagnostics (:mod:`regen_bench.evaluation.phase`; NaN without ``segments``, the true
    segments of each test recording, and ``class_cyclic`` ``(K,)``): ``phase_mae`` over every
    estimated step, ``locked`` / ``locked_share`` the number / share of locked test recordings
    (the lock rule: final estimated phase < 0.5 while the truth reaches 1), and
    ``bip_mse_median`` the median of the per-recording MSEs. ``metrics["per_recording"]`` holds
    ``{"bip_mse", "phase_mae", "locked"}``, one value per test recording, in order;
    ``metrics["phases"]`` the estimated phase per step of each test recording (NaN: no inference).
    Returns ``({mode: metrics}, {mode: [commands per recording (T_i, D_c) metres]})`` for ``modes``.
    """
    K = len(pipeline.library.class_names)
    results, generated = {}, {}
    step_secs = []
    if stream:
        for x_m, c_m in zip(observed_m, controlled_m):
            _, _, _, secs = stream_interaction(pipeline, x_m, c_m[0])
            step_secs.append(secs)
    step_p = percentiles(np.concatenate(step_secs) if step_secs else np.zeros(0))
    for mode in modes:
        sq, sq_m, sq_inf, covered, n_steps, bip = [], [], [], 0, 0, []
        gen, phase = [], _PhaseTally(segments, class_cyclic)
        for r, (x, c, c_m, y) in enumerate(zip(observed, controlled, controlled_m, targets)):
            # a single library has no classes to choose: both modes run the same (gate-free) pipeline
            optimal = mode == "optimal" and not pipeline.library.single
            probs = np.eye(K)[np.asarray(y, dtype=np.int64)] if optimal else None
            run = run_interaction(pipeline, x, c[0], probs=probs)
            sq.append(((run.commands - c) ** 2).ravel())
            cmd_m = pipeline.controlled_norm.inverse_transform(run.commands)
            gen.append(cmd_m)
            sq_m.append(((cmd_m - c_m) ** 2).ravel())
            inferred = run.primitives >= 0
            sq_inf.append(((run.commands[inferred] - c[inferred]) ** 2).ravel())
            covered += int(inferred.sum())
            n_steps += len(y)
            bip.append(run.bip_seconds[inferred])
            phase.add(r, run.phases)
        bip_p = percentiles(np.concatenate(bip))
        per_mse = [float(np.mean(v)) for v in sq]
        m = {
            "bip_mse": float(np.mean(np.concatenate(sq))),
            **rmse_in_units(np.concatenate(sq_m), controlled_unit, "bip"),
            "bip_mse_inferred": _mean_or_nan(np.concatenate(sq_inf)),
            "coverage": covered / max(n_steps, 1),
            "bip_time_mean_s": bip_p["mean"], "bip_time_p50_s": bip_p["p50"], "bip_time_p99_s": bip_p["p99"],
            "step_time_mean_s": step_p["mean"], "step_time_p50_s": step_p["p50"],
            "step_time_p99_s": step_p["p99"],
            "realtime_margin": (1.0 / fps) / step_p["p99"] if step_p["p99"] > 0 else float("nan"),
            "bip_dofs": float(pipeline.library.n_dofs),
            "bip_mse_median": float(np.median(per_mse)),
            **phase.summary(),
        }
        m["per_recording"] = {"bip_mse": per_mse, **phase.per_recording()}
        m["phases"] = [p.tolist() for p in phase.traces]
        results[mode] = m
        generated[mode] = gen
    return results, generated


class _PhaseTally:
    """Phase errors and lock flags of one mode's test recordings (NaN without segments)."""

    def __init__(self, segments, class_cyclic):
        self.segments, self.cyclic = segments, class_cyclic
        self.errors, self.mae, self.locked, self.traces = [], [], [], []

    def add(self, r: int, phases: np.ndarray) -> None:
        """Recording ``r``'s estimated phases ``(T,)`` (NaN without inference)."""
        self.traces.append(np.asarray(phases, dtype=np.float64))
        if self.segments is None:
            self.mae.append(float("nan"))
            self.locked.append(float("nan"))
            return
        segs = self.segments[r]
        truth = true_phases(segs, len(phases))
        cyc = np.zeros(len(phases), dtype=bool)
        for seg in segs:
            cyc[seg.start:seg.stop] = bool(self.cyclic[seg.label]) if self.cyclic is not None else False
        err = phase_errors(phases, truth, cyc)
        self.errors.append(err[np.isfinite(err)])
        self.mae.append(_mean_or_nan(self.errors[-1]))
        self.locked.append(float(recording_locked(phases, segs)))

    def summary(self) -> dict:
        """``phase_mae`` (pooled over steps), ``locked`` (count), ``locked_share``."""
        if self.segments is None or not self.locked:
            return {"phase_mae": float("nan"), "locked": float("nan"), "locked_share": float("nan")}
        n = float(np.sum(self.locked))
        return {"phase_mae": _mean_or_nan(np.concatenate(self.errors)), "locked": n,
                "locked_share": n / len(self.locked)}

    def per_recording(self) -> dict:
        return {"phase_mae": list(self.mae), "locked": list(self.locked)}


def _mean_or_nan(values: np.ndarray) -> float:
    """Mean of a 1-D array, NaN when it is empty."""
    return float(np.mean(values)) if values.size else float("nan")
