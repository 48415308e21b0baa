"""A cell's work as cached stages with declared inputs (no Hydra here).

Stages and what their keys read:

- ``rwae``: the plain RWAE search + refit (RWAE + CL). Reads the data
  fingerprint, split arguments, search space, profile, seed — NOT the
  segmentation, so Seg/SegW/NoSeg share one model (thesis Table 4.3 caption).
- ``mtl``: the MTL RWAE search + refit; reads the segmentation setting too.
- ``classifier``: the separate classifier search + refit; shared by
  RWAE + CL and CL-only cells with the same segmentation.
- ``library`` / ``optimal``: the BIP library and its optimal-classification metrics
  (:mod:`regen_bench.library_stage`).
- ``baselines``: majority / linear classifiers, hold-still and class-mean
  trajectories; read only the prepared data (one per dataset x setting,
  shared by the three models).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from regen_bench.cache import StageCache, load_json, save_json, stage_key
from regen_bench.net_options import (cls_weight, model_agent_dofs, model_input, network_source, refit_mode,
                                      search_batched, sequences_for)
from regen_bench.reference_nets import compute_or_import

__all__ = ["CellSpec", "derive_seed", "sequences_for", "model_input", "refit_mode", "run_search_stage",
           "search_batched", "model_agent_dofs", "STAGE_VERSIONS"]

log = logging.getLogger(__name__)

# searches "2": CV folds grouped by subject pair, thesis loss scaling; optimal "2": bip_mse_inferred;
# optimal "3", baselines "2": joint-angle RMSE in degrees; baselines "3": exact linear baseline, per-recording values
# library "3": partial (half-cycle) demos' weights filled in from the complete demos' prior, steps per
# covered phase bound the basis size; optimal "4": phase diagnostics and per-recording values
STAGE_VERSIONS = {"rwae": "2", "mtl": "2", "classifier": "2", "library": "3", "optimal": "4",
                  "baselines": "3"}


@dataclass(frozen=True)
class CellSpec:
    """Everything a cell reads, as plain values."""

    data: dict
    setting: str
    zcv_threshold: float | None
    segment_source: str
    model_name: str
    model_kind: str
    hidden: int
    bip: dict
    gate: dict
    space: dict
    epochs: int
    batch_size: int
    n_trials: int
    n_folds: int
    test_fraction: float
    refit_seeds: int
    patience: int | None
    max_recordings: int | None
    seed: int
    device: str
    cache: bool
    storage: str | None
    sweeps: str
    results: str
    sweep_name: str
    segmentation_name: str
    extra: dict = field(default_factory=dict)
    recon: str = "sum"          # model.recon: sum | mean (RWAE reconstruction over DOFs)
    imq_scale: str = "raw"      # model.imq_scale: raw | dim (C = 2 D_z c)
    generator: dict = field(default_factory=lambda: {"name": "bip"})  # the generator group

    @property
    def generator_name(self) -> str:
        return str(self.generator.get("name", "bip"))

    @property
    def cell(self) -> str:
        from regen_bench.methods.options import method_cell_name

        return method_cell_name(self.model_name, self.generator_name, self.segmentation_name)

    @property
    def level(self) -> str:
        return "interaction" if self.setting == "noseg" else "segment"


def derive_seed(seed: int, *parts) -> int:
    """A 31-bit seed derived from the run seed and labels (cell, trial, fold...)."""
    words = [int(seed)] + [int.from_bytes(str(p).encode()[:8].ljust(8, b"\0"), "little") % (2**32)
                           for p in parts]
    return int(np.random.SeedSequence(words).generate_state(1)[0] % (2**31 - 1))


def _search_config(spec: CellSpec, role: str, agent_dofs=None) -> dict:
    cfg = {"space": role_space(spec, role), "epochs": spec.epochs, "batch_size": spec.batch_size,
           "n_trials": spec.n_trials, "n_folds": spec.n_folds, "refit_seeds": spec.refit_seeds,
           "patience": spec.patience, "hidden": spec.hidden, "role": role,
           "device": "cpu" if spec.device == "cpu" else "accel"}
    if role != "rwae":
        cfg["setting"] = spec.setting
    if model_input(spec) != "absolute":  # only when it changes the nets: thesis keys stay as they were
        cfg["input"] = model_input(spec)
    if refit_mode(spec) != "full":  # full: the refit as it was, under the keys it had
        cfg["refit_epochs"] = refit_mode(spec)
        cfg["refit_keep"] = "last"  # the refit's final weights, where the search stopped
    if cls_weight(spec, role) != 1.0:  # eq. 3.2's weight keeps the keys as they were
        cfg["cls_weight"] = cls_weight(spec, role)
    if role in ("rwae", "mtl"):
        cfg.update(recon=spec.recon, imq_scale=spec.imq_scale)
        if agent_dofs is not None:  # only when it changes the model: shared-layer keys stay as they were
            cfg["agent_dofs"] = [int(d) for d in agent_dofs]
    return cfg


def role_space(spec: CellSpec, role: str) -> dict:
    """The Table A.1 domains a role searches: the classifier ignores latent_dim and lam."""
    from regen_bench.tuning.space import CLASSIFIER_PARAMS, restrict_space

    return restrict_space(spec.space, CLASSIFIER_PARAMS) if role == "classifier" else dict(spec.space)


def search_key(spec: CellSpec, role: str, data_key: str, prep_fingerprint: str, agent_dofs=None) -> str:
    """Stage key of a network search; the plain RWAE does not read the segmentation.
    agent_dofs: :func:`model_agent_dofs` (None: shared layers, the key it always had)."""
    fp = data_key if role == "rwae" else prep_fingerprint
    return stage_key(role, STAGE_VERSIONS[role], _search_config(spec, role, agent_dofs), fingerprint=fp,
                     seed=spec.seed)


class _SearchFits:
    """The fits of one role's search: training sets per fold, parameters, seeds, trainers."""

    def __init__(self, spec: CellSpec, role: str, prep):
        self.spec, self.role, self.prep = spec, role, prep
        self.n_classes = len(prep.class_names)
        self.weights = np.asarray(prep.class_weights, dtype=np.float64)
        self.both = role in ("rwae", "mtl")
        self.agent_dofs = model_agent_dofs(spec, prep) if self.both else None
        self.epochs = spec.epochs  # the refit's may be fewer (tuning.refit_epochs=search)
        self.keep = "best"  # the refit under tuning.refit_epochs=search keeps its last epoch
        self._sets: dict = {}

    def sequence_set(self, idx):
        """The SequenceSet of recordings ``idx`` (None: None), built once per index set."""
        from regen_bench.nets import SequenceSet

        if idx is None:
            return None
        key = tuple(int(i) for i in idx)
        if key not in self._sets:
            xs, ys, agents = sequences_for(self.prep, idx, self.both, model_input(self.spec))
            self._sets[key] = SequenceSet.from_sequences(xs, ys, None if self.agent_dofs is None else agents)
        return self._sets[key]

    def net_params(self, params: dict):
        from regen_bench.nets import NetParams

        return NetParams(latent_dim=int(params.get("latent_dim", 16)),
                         lam=float(params.get("lam", 1.0)), lr=float(params["lr"]),
                         dropout=float(params["dropout"]), hidden=self.spec.hidden,
                         recon=self.spec.recon, mmd_scale_by_dim=self.spec.imq_scale == "dim",
                         agent_dofs=self.agent_dofs, cls_weight=cls_weight(self.spec, self.role))

    def train_config(self, seed: int, desc: str):
        from regen_bench.nets import TrainConfig

        sp = self.spec
        return TrainConfig(epochs=self.epochs, batch_size=sp.batch_size, patience=sp.patience,
                           seed=seed, device=sp.device, progress=bool(sp.extra.get("progress", False)),
                           desc=desc, keep=self.keep)

    def fit(self, fits: list[tuple[dict, object, object, int, str]], batched: bool):
        """fits: ``(params, train_idx, val_idx or None, seed, desc)``; one TrainResult each."""
        from regen_bench.nets import Member, train_classifier, train_members, train_rwae

        k = self.n_classes if self.role != "rwae" else 0
        w = None if self.role == "rwae" else self.weights
        if not batched:
            train = train_classifier if self.role == "classifier" else train_rwae
            return [train(self.sequence_set(tr), self.sequence_set(va), self.net_params(p),
                          self.train_config(seed, desc), n_classes=k, class_weights=w)
                    for p, tr, va, seed, desc in fits]
        members = [Member(self.net_params(p), seed, self.sequence_set(tr), self.sequence_set(va), desc)
                   for p, tr, va, seed, desc in fits]
        cfg = self.train_config(0, f"{self.role} x{len(members)}")
        kind = "classifier" if self.role == "classifier" else "rwae"
        return train_members(kind, members, cfg, n_classes=k, class_weights=w)

    def fold_fits(self, params: dict, trial_index: int):
        sp, role = self.spec, self.role
        return [(params, tr, va, derive_seed(sp.seed, role, "trial", trial_index, "fold", f),
                 f"{role} trial {trial_index} fold {f}") for f, (tr, va) in enumerate(self.prep.folds)]

    def trial_outcome(self, results, trial_index: int) -> dict:
        """Fold results -> the objective's outcome (the first failing fold fails the trial); its attrs
        hold each fold's validation-best epoch and learning curves (:mod:`regen_bench.tuning.refit`)."""
        from regen_bench.tuning.refit import compact_history

        scores, attrs = [], {}
        for f, res in enumerate(results):
            if res.status != "done":
                return {"value": None, "folds": scores, "reason": f"fold {f}: {res.reason}"}
            scores.append(float(res.best_val_loss))
            attrs[f"best_epoch_{f}"] = int(res.best_epoch)
            attrs[f"history_{f}"] = compact_history(res.history)
            log.info("%s trial %d fold %d: val loss %.5f", self.role, trial_index, f, res.best_val_loss)
        return {"value": float(np.mean(scores)), "folds": scores, "attrs": attrs}


def _run_trials(fits: _SearchFits, storage, key: str, space, batched: bool):
    """The Optuna study of a search (one trial = the mean validation loss over the folds)."""
    from regen_bench.tuning import run_study, run_study_batched

    spec, role = fits.spec, fits.role
    started = time.perf_counter()
    done_trials = []

    def objective(params, trial_index):
        t_trial = time.perf_counter()
        results = []
        for one in fits.fold_fits(params, trial_index):  # a failing fold ends the trial
            results.append(fits.fit([one], False)[0])
            if results[-1].status != "done":
                break
        out = fits.trial_outcome(results, trial_index)
        if out["value"] is None:
            return out
        done_trials.append(time.perf_counter() - t_trial)
        mean_t = float(np.mean(done_trials))
        eta = (spec.n_trials - trial_index - 1) * mean_t + spec.refit_seeds * mean_t / spec.n_folds
        log.info("%s trial %d/%d: mean val loss %.5f (%.0f s); search ETA %.0f s (%.0f s so far)",
                 role, trial_index + 1, spec.n_trials, out["value"], done_trials[-1], eta,
                 time.perf_counter() - started)
        return out

    def batch_objective(entries):
        t_batch = time.perf_counter()
        flat = [f for params, idx in entries for f in fits.fold_fits(params, idx)]
        results = fits.fit(flat, True)
        n = spec.n_folds
        outs = [fits.trial_outcome(results[i * n:(i + 1) * n], idx)
                for i, (_, idx) in enumerate(entries)]
        log.info("%s: %d trials x %d folds as %d members in %.0f s", role, len(entries), n,
                 len(flat), time.perf_counter() - t_batch)
        return outs

    if batched:
        return run_study_batched(storage, key, space, spec.n_trials, spec.seed, batch_objective)
    return run_study(storage, key, space, spec.n_trials, spec.seed, objective)


def _collect_trials(study, role: str, n_folds: int) -> list[dict]:
    trials = []
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        if "trial_index" not in t.user_attrs or t.user_attrs.get("yielded"):
            continue
        if t.state.name not in ("COMPLETE", "FAIL") or (t.state.name == "FAIL"
                                                          and not t.user_attrs.get("failed_run")):
            continue
        trials.append({"role": role, "trial": int(t.user_attrs["trial_index"]), "state": t.state.name,
                       "value": t.value, "reason": t.user_attrs.get("reason", ""),
                       "params": t.user_attrs.get("params_json", {}),
                       "folds": [t.user_attrs[f"fold_{i}"] for i in range(n_folds)
                                 if f"fold_{i}" in t.user_attrs],
                       "best_epochs": [t.user_attrs.get(f"best_epoch_{i}") for i in range(n_folds)
                                       if f"fold_{i}" in t.user_attrs]})
    return trials


def _search_best(fits: _SearchFits, storage, key: str, space, batched: bool, fixed_params,
                 fixed_epochs=None) -> tuple[list, dict, Any]:
    """(trials, best trial, study) of a search; ``fixed_params``: no search, these parameters and the
    validation-best epochs ``fixed_epochs`` of the trial they came from (trial -1, study None)."""
    if fixed_params is not None:
        return [], {"trial": -1, "state": "FIXED", "value": None, "reason": "evaluation.outer_search=first",
                    "params": dict(fixed_params), "folds": [], "best_epochs": list(fixed_epochs or [])}, None
    study = _run_trials(fits, storage, key, space, batched)
    trials = _collect_trials(study, fits.role, fits.spec.n_folds)
    done = [t for t in trials if t["state"] == "COMPLETE"]
    if not done:
        reasons = "; ".join(t["reason"] for t in trials) or "no trial finished"
        raise RuntimeError(f"{fits.role} search: every trial failed ({reasons})")
    return trials, min(done, key=lambda t: (t["value"], t["trial"])), study


def run_search_stage(cache: StageCache, spec: CellSpec, role: str, prep, data_key: str,
                     storage, fixed_params: dict | None = None, fixed_epochs: list | None = None) -> tuple[Any, str]:
    """Optuna search (k-fold) + refit for one network role; returns (CacheHit, key).

    With :func:`search_batched` the folds of all free trials train as one
    batch of members, then the refit seeds as another. fixed_params: refit these (an earlier
    outer fold's choice, ``evaluation.outer_search=first``) without a search, for that fold's
    validation-best epochs ``fixed_epochs`` (tuning.refit_epochs=search); both enter the key.
    """
    from regen_bench.nets import save_model
    from regen_bench.tuning import parse_space
    from regen_bench.tuning.refit import loss_shares, refit_epoch_count, search_history

    fits = _SearchFits(spec, role, prep)
    key = search_key(spec, role, data_key, prep.fingerprint, fits.agent_dofs)
    if fixed_params is not None:
        key = stage_key(role, STAGE_VERSIONS[role], {"refit_of": key, "params": dict(fixed_params),
                                                         "best_epochs": list(fixed_epochs or [])},
                        fingerprint=prep.fingerprint, seed=spec.seed)
    space = parse_space(role_space(spec, role))
    batched = search_batched(spec)

    def compute(directory: Path):
        t0 = time.perf_counter()
        # the study is named by the stage key (search and full refits run their own, identically seeded trials)
        trials, best, study = _search_best(fits, storage, key, space, batched, fixed_params, fixed_epochs)
        refit = {"mode": refit_mode(spec), "best_epochs": best.get("best_epochs", []),
                 "epochs": refit_epoch_count(best.get("best_epochs", []), spec.epochs, refit_mode(spec))}
        if refit["mode"] == "search" and not any(e is not None for e in refit["best_epochs"]):
            log.warning("%s: the chosen trial recorded no best epochs (a study from before "
                        "tuning.refit_epochs); the refit trains all %d epochs", role, spec.epochs)
        fits.epochs = refit["epochs"]
        fits.keep = refit["keep"] = "last" if refit["mode"] == "search" else "best"
        log.info("%s refit: %d epochs (tuning.refit_epochs=%s; the chosen trial's best epochs %s)", role,
                 refit["epochs"], refit["mode"], refit["best_epochs"])
        refits = [(best["params"], prep.train_idx, None, derive_seed(spec.seed, role, "refit", s),
                   f"{role} refit {s}") for s in range(spec.refit_seeds)]
        histories, shares, refit["kept_epochs"] = [], [], []
        for s, res in enumerate(fits.fit(refits, batched)):
            if res.status != "done":
                raise RuntimeError(f"{role} refit seed {s} failed: {res.reason}")
            save_model(res.model, directory / f"model_s{s}.pt")
            refit["kept_epochs"].append(int(res.best_epoch))
            for h in res.history:
                histories.append({"seed": s, "role": role, **h})
            if role != "classifier":
                shares.append({"seed": s, **loss_shares(res.history, float(best["params"].get("lam", 1.0)),
                                                        cls_weight(spec, role))})
        save_json(directory / "search.json", {"trials": trials, "best": best, "history": histories,
                                              "refit_epochs": refit, "loss_shares": shares,
                                              "search_history": [] if study is None else search_history(study, role, spec.n_folds)})
        return {"best_params": best["params"], "best_value": best["value"],
                "seconds": time.perf_counter() - t0}

    return compute_or_import(cache, *network_source(spec), role, key, compute), key


def load_search(hit):
    """(models per refit seed, search.json dict) of a search stage artifact."""
    from regen_bench.nets import load_model

    meta = load_json(Path(hit.path) / "search.json")
    models = []
    s = 0
    while (Path(hit.path) / f"model_s{s}.pt").is_file():
        models.append(load_model(Path(hit.path) / f"model_s{s}.pt"))
        s += 1
    return models, meta
