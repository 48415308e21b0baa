"""The ``regressor`` stage: Optuna search (k-fold) + refit of the recurrent regressor, cached.

The networks' protocol (:mod:`regen_bench.stages`): the same study runner,
trial objective (mean validation loss over the folds, a failing fold fails
the trial), refit seeds and ``tuning.space`` domains where they apply (the
classifier's: ``lr`` and ``dropout``; the regressor has no latent space and
no MMD). The key reads the data key (not the segmentation: the regressor
reads no labels, so Seg and No Seg share one model, as the plain RWAE does),
the search config and the seed.
"""

from __future__ import annotations

import time
from pathlib import Path

from regen_bench.cache import save_json, stage_key
from regen_bench.net_options import network_source
from regen_bench.reference_nets import compute_or_import
from regen_bench.stages import CellSpec, _collect_trials, _run_trials, _SearchFits, derive_seed, role_space

__all__ = ["ROLE", "regressor_key", "run_regressor_stage", "STAGE_VERSION"]

ROLE = "regressor"
STAGE_VERSION = "1"


class _RegressorFits(_SearchFits):
    """The regressor's fits: frames ``[observed | controlled]``, no targets, trained one at a time."""

    def __init__(self, spec: CellSpec, prep):
        super().__init__(spec, "classifier", prep)  # the classifier's domains (lr, dropout)
        self.role = ROLE

    def sequence_set(self, idx):
        from regen_bench.methods.generators.regressor import regression_set

        if idx is None:
            return None
        key = tuple(int(i) for i in idx)
        if key not in self._sets:
            self._sets[key] = regression_set(self.prep, idx)
        return self._sets[key]

    def fit(self, fits, batched: bool):
        from regen_bench.methods.generators.regressor import train_regressor

        d_o = self.prep.observed[0].shape[1]
        return [train_regressor(self.sequence_set(tr), self.sequence_set(va), d_o, self.net_params(p),
                                self.train_config(seed, desc)) for p, tr, va, seed, desc in fits]


def _config(spec: CellSpec) -> dict:
    return {"space": role_space(spec, "classifier"), "epochs": spec.epochs, "batch_size": spec.batch_size,
            "n_trials": spec.n_trials, "n_folds": spec.n_folds, "refit_seeds": spec.refit_seeds,
            "patience": spec.patience, "hidden": spec.hidden, "role": ROLE,
            "device": "cpu" if spec.device == "cpu" else "accel"}


def regressor_key(spec: CellSpec, data_key: str) -> str:
    return stage_key(ROLE, STAGE_VERSION, _config(spec), fingerprint=data_key, seed=spec.seed)


def run_regressor_stage(cache, spec: CellSpec, prep, data_key: str, storage):
    """Search + refit of the regressor; returns (CacheHit, key). Artifacts: ``model_s<seed>.pt``
    and ``search.json`` as a network search stage writes them (so :func:`regen_bench.stages.load_search`
    reads them and the record's trials/history rows follow)."""
    from regen_bench.nets import save_model
    from regen_bench.tuning import parse_space

    fits = _RegressorFits(spec, prep)
    key = regressor_key(spec, data_key)
    space = parse_space(role_space(spec, "classifier"))

    def compute(directory: Path):
        t0 = time.perf_counter()
        study = _run_trials(fits, storage, key, space, False)
        trials = _collect_trials(study, ROLE, spec.n_folds)
        done = [t for t in trials if t["state"] == "COMPLETE"]
        if not done:
            raise RuntimeError(f"regressor search: every trial failed "
                               f"({'; '.join(t['reason'] for t in trials) or 'no trial finished'})")
        best = min(done, key=lambda t: (t["value"], t["trial"]))
        refits = [(best["params"], prep.train_idx, None, derive_seed(spec.seed, ROLE, "refit", s),
                   f"{ROLE} refit {s}") for s in range(spec.refit_seeds)]
        histories = []
        for s, res in enumerate(fits.fit(refits, False)):
            if res.status != "done":
                raise RuntimeError(f"regressor refit seed {s} failed: {res.reason}")
            save_model(res.model, directory / f"model_s{s}.pt")
            histories.extend({"seed": s, "role": ROLE, **h} for h in res.history)
        save_json(directory / "search.json", {"trials": trials, "best": best, "history": histories})
        return {"best_params": best["params"], "best_value": best["value"], "seconds": time.perf_counter() - t0}

    return compute_or_import(cache, *network_source(spec), ROLE, key, compute), key
