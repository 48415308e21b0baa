"""Metrics of thesis Section 4.3 (Tables 4.3, 4.4, Figure 4.7)."""

from regen_bench.evaluation.evaluate import (InteractionRun, evaluate_networks, evaluate_pipeline,
                                             run_interaction, stream_interaction)
from regen_bench.evaluation.metrics import (accuracy, balanced_accuracy, confusion_matrix, cross_entropy,
                                            normalise_rows, per_class_scores, percentiles)

__all__ = ["InteractionRun", "evaluate_networks", "evaluate_pipeline", "run_interaction",
           "stream_interaction", "accuracy", "balanced_accuracy", "confusion_matrix", "cross_entropy",
           "normalise_rows", "per_class_scores", "percentiles"]
