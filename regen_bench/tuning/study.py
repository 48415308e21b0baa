"""One Optuna study per search: resume-safe, duplicate-free, shareable by many workers.

Trials are identified by a ``trial_index`` user attribute; parameters derive
from ``(seed, trial_index)`` (:func:`~regen_bench.tuning.space.sample_params`).
A worker claims the lowest index that is neither complete nor being run by a
live worker: it asks the storage for a trial, tags it with the index, and
yields if a lower-numbered trial claimed the same index (so two workers never
run the same index). A trial left RUNNING by a killed worker on this host
(its pid is gone) or with a stale heartbeat is marked FAIL and its index is
run again, once. Rerunning a finished study adds nothing.

A running trial's ``heartbeat`` attribute is refreshed every
``heartbeat_interval`` seconds from a background thread while its objective
runs (Optuna's own RDB heartbeat only works with ``study.optimize``, not with
ask/tell, and not with the journal storage), so a peer on another host reaps
a trial only when no heartbeat came for ``grace_period`` seconds. A worker
whose trial was reaped anyway (e.g. a network partition) drops its result and
goes on instead of crashing.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import time
from pathlib import Path
from typing import Callable

import optuna
from optuna.trial import TrialState

from regen_bench.tuning.space import Domain, sample_params, to_distributions

__all__ = ["open_storage", "run_study", "run_study_batched", "completed_trials", "TrialOutcome"]

log = logging.getLogger(__name__)
optuna.logging.set_verbosity(optuna.logging.WARNING)

HEARTBEAT_STALE_S = 1800.0     # grace period: a trial without a heartbeat this long on another host is dead
HEARTBEAT_INTERVAL_S = 60.0    # a running trial refreshes its heartbeat this often


class TrialOutcome(dict):
    """What an objective returns: ``value`` (float or None when failed), ``folds`` (list), ``reason``."""


def open_storage(storage: str | None, default_path: str | os.PathLike):
    """An RDB URL (``postgresql+psycopg://...``, ``sqlite:///...``) or a journal file (default)."""
    if storage and "://" in str(storage):
        return optuna.storages.RDBStorage(str(storage), engine_kwargs={"pool_pre_ping": True})
    path = Path(storage) if storage else Path(default_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    return JournalStorage(JournalFileBackend(str(path)))


def _alive(attrs: dict, grace: float = HEARTBEAT_STALE_S) -> bool:
    if attrs.get("host") == socket.gethostname():
        pid = attrs.get("pid")
        if pid is None:
            return True
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
    return time.time() - float(attrs.get("heartbeat", time.time())) < grace


def completed_trials(study: optuna.Study) -> dict[int, optuna.trial.FrozenTrial]:
    """COMPLETE (and recorded-failed) trials by index; the first per index wins."""
    out = {}
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        idx = t.user_attrs.get("trial_index")
        if idx is None or idx in out:
            continue
        if t.state == TrialState.COMPLETE or (t.state == TrialState.FAIL and t.user_attrs.get("failed_run")):
            out[idx] = t
    return out


def _reap_dead(study: optuna.Study, grace: float = HEARTBEAT_STALE_S) -> None:
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if not _alive(t.user_attrs, grace):
            log.info("trial %d (index %s) was left running by a dead worker; marking it failed",
                     t.number, t.user_attrs.get("trial_index"))
            try:
                study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
            except Exception as exc:  # another worker may have reaped it first
                log.debug("could not reap trial %d: %s", t.number, exc)


def _claim(study: optuna.Study, n_trials: int, grace: float = HEARTBEAT_STALE_S, wait: bool = True):
    """Ask for a trial and bind it to the lowest free index; None when all are done
    (``wait=False``: also None when every remaining index is being run by others)."""
    while True:
        _reap_dead(study, grace)
        trials = study.get_trials(deepcopy=False)
        done = set(completed_trials(study))
        running = {t.user_attrs.get("trial_index") for t in trials if t.state == TrialState.RUNNING}
        free = [i for i in range(n_trials) if i not in done and i not in running]
        if not free:
            if len(done) >= n_trials or not wait:
                return None
            time.sleep(0.2)  # others are running the remaining indices: wait for them
            continue
        trial = study.ask()
        idx = free[0]
        # who runs it first, then the index: a worker killed in between leaves a trial a peer can judge
        trial.set_user_attr("host", socket.gethostname())
        trial.set_user_attr("pid", os.getpid())
        trial.set_user_attr("heartbeat", time.time())
        trial.set_user_attr("trial_index", idx)
        # a lower-numbered trial with the same index wins; wait until lower ones are tagged
        deadline = time.time() + 10.0
        while True:
            lower = [t for t in study.get_trials(deepcopy=False)
                     if t.number < trial.number and t.state == TrialState.RUNNING]
            untagged = [t for t in lower if "trial_index" not in t.user_attrs]
            if not untagged or time.time() > deadline:
                break
            time.sleep(0.05)
        clash = [t for t in study.get_trials(deepcopy=False)
                 if t.number < trial.number and t.user_attrs.get("trial_index") == idx
                 and t.state in (TrialState.RUNNING, TrialState.COMPLETE)]
        if clash:
            trial.set_user_attr("yielded", True)
            study.tell(trial, state=TrialState.FAIL)
            continue
        return idx, trial


class _Heartbeat:
    """Refresh a running trial's ``heartbeat`` user attribute every ``interval`` s (context manager)."""

    def __init__(self, study: optuna.Study, trial, interval: float | None):
        self.storage, self.trial_id, self.interval = study._storage, trial._trial_id, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"heartbeat-{trial.number}", daemon=True)

    def _beat(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.storage.set_trial_user_attr(self.trial_id, "heartbeat", time.time())
            except optuna.exceptions.UpdateFinishedTrialError:
                log.warning("trial id %d was finished by a peer while it ran; heartbeat stopped", self.trial_id)
                return
            except Exception as exc:  # a storage hiccup: the next beat retries
                log.warning("trial id %d: heartbeat not recorded (%s)", self.trial_id, exc)

    def __enter__(self) -> "_Heartbeat":
        if self.interval:
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()


def _reaped(study: optuna.Study, trial) -> bool:
    return study._storage.get_trial(trial._trial_id).state != TrialState.RUNNING


def run_study(storage, study_name: str, space: tuple[Domain, ...], n_trials: int, seed: int,
              objective: Callable[[dict, int], TrialOutcome], direction: str = "minimize",
              heartbeat_interval: float | None = HEARTBEAT_INTERVAL_S,
              grace_period: float = HEARTBEAT_STALE_S) -> optuna.Study:
    """Run the missing trials ``0..n_trials-1`` of ``study_name`` and return the study.

    objective(params, trial_index) -> TrialOutcome(value=..., folds=[...], reason="").
    A failed outcome (value None) is recorded as a FAIL trial with its reason
    and is not rerun. ``heartbeat_interval`` (None: off) and ``grace_period``
    in seconds: see the module docstring. It is :func:`run_study_batched` with
    batches of one trial.
    """
    return run_study_batched(storage, study_name, space, n_trials, seed,
                             lambda entries: [objective(params, idx) for params, idx in entries],
                             direction=direction, max_batch=1, heartbeat_interval=heartbeat_interval,
                             grace_period=grace_period)


def _record(study: optuna.Study, trial, params: dict, outcome: dict, dists: dict) -> None:
    """Store an objective's outcome on its trial: fold scores and attributes, then COMPLETE or FAIL."""
    folds = [float(v) for v in outcome.get("folds", [])]
    for i, v in enumerate(folds):
        trial.set_user_attr(f"fold_{i}", v)
    trial.set_user_attr("params_json", {k: params[k] for k in sorted(params)})
    for k, v in (outcome.get("attrs") or {}).items():
        trial.set_user_attr(k, v)
    value = outcome.get("value")
    if value is None:
        trial.set_user_attr("failed_run", True)
        trial.set_user_attr("reason", str(outcome.get("reason", "failed")))
        study.tell(trial, state=TrialState.FAIL)
        return
    for name, dist in dists.items():
        study._storage.set_trial_param(trial._trial_id, name, dist.to_internal_repr(params[name]),
                                       dist)
    study.tell(trial, float(value))


def run_study_batched(storage, study_name: str, space: tuple[Domain, ...], n_trials: int,
                      seed: int, objective: Callable[[list[tuple[dict, int]]], list[TrialOutcome]],
                      direction: str = "minimize", max_batch: int | None = None,
                      heartbeat_interval: float | None = HEARTBEAT_INTERVAL_S,
                      grace_period: float = HEARTBEAT_STALE_S) -> optuna.Study:
    """:func:`run_study` with the missing trials trained together.

    A batch claims (by index, as :func:`run_study`) every free index, at most
    ``max_batch``, before it trains them: objective([(params, trial_index),
    ...]) -> one outcome per entry, in order; each is then recorded exactly as
    :func:`run_study` records it. Indices that other workers run are left to
    them (this worker waits for them, as in :func:`run_study`, once it has
    none of its own to run). Every claimed trial's heartbeat is refreshed
    while the batch trains. A worker killed mid-batch leaves its claimed
    trials RUNNING; the next run reaps them and trains their indices again.
    """
    study = optuna.create_study(storage=storage, study_name=study_name, direction=direction,
                                load_if_exists=True)
    dists = to_distributions(space)
    while True:
        claimed = _claim(study, n_trials, grace_period)
        if claimed is None:
            break
        batch = [claimed]
        while max_batch is None or len(batch) < max_batch:
            more = _claim(study, n_trials, grace_period, wait=False)
            if more is None:
                break
            batch.append(more)
        entries = [(sample_params(space, seed, idx), idx) for idx, _ in batch]
        if len(entries) == 1:
            log.info("%s: trial %d/%d %s", study_name, entries[0][1] + 1, n_trials,
                     ", ".join(f"{k}={v:.4g}" for k, v in entries[0][0].items()))
        else:
            log.info("%s: trials %s as one batch", study_name,
                     ", ".join(f"{idx + 1}/{n_trials}" for idx, _ in batch))
        with contextlib.ExitStack() as beats:
            for _, trial in batch:
                beats.enter_context(_Heartbeat(study, trial, heartbeat_interval))
            outcomes = objective(entries)
        if len(outcomes) != len(entries):
            raise ValueError(f"batched objective returned {len(outcomes)} outcomes for "
                             f"{len(entries)} trials")
        for (params, idx), (_, trial), outcome in zip(entries, batch, outcomes):
            if _reaped(study, trial):
                log.warning("%s: trial %d (index %d) was failed by a peer that thought this worker "
                            "dead; its result is dropped and the index runs again", study_name,
                            trial.number, idx)
                continue
            _record(study, trial, params, outcome, dists)
    return study
