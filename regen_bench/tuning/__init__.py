"""Optuna random search inside each cell (thesis Appendix A)."""

from regen_bench.tuning.space import Domain, parse_space, sample_params, to_distributions
from regen_bench.tuning.study import (TrialOutcome, completed_trials, open_storage, run_study,
                                    run_study_batched)

__all__ = ["Domain", "parse_space", "sample_params", "to_distributions", "TrialOutcome",
           "completed_trials", "open_storage", "run_study", "run_study_batched"]
