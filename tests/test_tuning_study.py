"""Resume-safe, reproducible random search (thesis Appendix A, Table A.1)."""

import numpy as np

from regen_bench.tuning import completed_trials, open_storage, parse_space, run_study, sample_params

SPACE = parse_space({"latent_dim": {"low": 5, "high": 20, "type": "int"},
                     "lam": {"low": 0.0, "high": 10.0},
                     "lr": {"low": 1e-4, "high": 1e-1, "log": True},
                     "dropout": {"low": 0.0, "high": 0.75}})


def test_params_depend_only_on_seed_and_index_and_stay_in_domain():
    a = [sample_params(SPACE, 3, i) for i in range(50)]
    b = [sample_params(SPACE, 3, i) for i in range(50)]
    assert a == b
    assert sample_params(SPACE, 4, 0) != a[0]
    for p in a:
        assert 5 <= p["latent_dim"] <= 20 and isinstance(p["latent_dim"], int)
        assert 0 <= p["lam"] <= 10 and 1e-4 <= p["lr"] <= 1e-1 and 0 <= p["dropout"] <= 0.75
    # log-uniform: about half the draws below the geometric midpoint 1e-2.5
    lrs = np.array([sample_params(SPACE, 0, i)["lr"] for i in range(400)])
    assert 0.4 < np.mean(lrs < 10 ** -2.5) < 0.6


def test_rerun_adds_no_trials_and_keeps_fold_scores(tmp_path):
    storage = open_storage(None, tmp_path / "journal.log")
    calls = []

    def objective(params, idx):
        calls.append(idx)
        return {"value": params["lam"], "folds": [params["lam"]] * 3}

    run_study(storage, "s", SPACE, 4, seed=0, objective=objective)
    study = run_study(storage, "s", SPACE, 4, seed=0, objective=objective)
    assert calls == [0, 1, 2, 3]
    done = completed_trials(study)
    assert sorted(done) == [0, 1, 2, 3]
    for idx, t in done.items():
        assert t.params == sample_params(SPACE, 0, idx)
        assert [t.user_attrs[f"fold_{i}"] for i in range(3)] == [t.value] * 3


def test_failed_trial_is_recorded_not_rerun(tmp_path):
    storage = open_storage(None, tmp_path / "journal.log")
    calls = []

    def objective(params, idx):
        calls.append(idx)
        return {"value": None, "reason": "loss diverged"} if idx == 1 else {"value": 1.0, "folds": [1.0]}

    run_study(storage, "s", SPACE, 3, seed=0, objective=objective)
    study = run_study(storage, "s", SPACE, 3, seed=0, objective=objective)
    assert calls == [0, 1, 2]
    t1 = completed_trials(study)[1]
    assert t1.state.name == "FAIL" and t1.user_attrs["reason"] == "loss diverged"


def test_interrupted_trial_is_rerun_once(tmp_path):
    storage = open_storage(None, tmp_path / "journal.log")

    class Boom(Exception):
        pass

    def dying(params, idx):
        if idx == 1:
            raise Boom  # the worker dies mid-trial
        return {"value": float(idx), "folds": [float(idx)]}

    try:
        run_study(storage, "s", SPACE, 3, seed=0, objective=dying)
    except Boom:
        pass
    # the trial left RUNNING belongs to this (live) pid: simulate a dead worker
    import optuna

    study = optuna.load_study(study_name="s", storage=storage)
    running = [t for t in study.get_trials() if t.state.name == "RUNNING"]
    assert len(running) == 1
    study._storage.set_trial_user_attr(running[0]._trial_id, "pid", 2 ** 22 + 12345)
    calls = []

    def fine(params, idx):
        calls.append(idx)
        return {"value": float(idx), "folds": [float(idx)]}

    study = run_study(storage, "s", SPACE, 3, seed=0, objective=fine)
    assert calls == [1, 2]
    assert sorted(completed_trials(study)) == [0, 1, 2]
    assert completed_trials(study)[1].params == sample_params(SPACE, 0, 1)


def test_batched_study_claims_by_index_stores_folds_and_resumes_a_killed_batch(tmp_path):
    import optuna

    from regen_bench.tuning import run_study_batched

    storage = open_storage(None, tmp_path / "journal.log")

    class Boom(Exception):
        pass

    def dying(entries):
        raise Boom  # the worker dies while the batch trains

    try:
        run_study_batched(storage, "s", SPACE, 4, seed=0, objective=dying, max_batch=3)
    except Boom:
        pass
    study = optuna.load_study(study_name="s", storage=storage)
    running = [t for t in study.get_trials() if t.state.name == "RUNNING"]
    assert sorted(t.user_attrs["trial_index"] for t in running) == [0, 1, 2]  # the batch's claims
    for t in running:  # simulate the dead worker
        study._storage.set_trial_user_attr(t._trial_id, "pid", 2 ** 22 + 12345)
    batches = []

    def fine(entries):
        batches.append([idx for _, idx in entries])
        assert all(p == sample_params(SPACE, 0, idx) for p, idx in entries)
        return [{"value": float(idx), "folds": [float(idx), 2.0 * idx]} if idx != 2
                else {"value": None, "folds": [1.0], "reason": "fold 1: diverged"} for _, idx in entries]

    study = run_study_batched(storage, "s", SPACE, 4, seed=0, objective=fine)
    again = run_study_batched(storage, "s", SPACE, 4, seed=0, objective=fine)
    assert batches == [[0, 1, 2, 3]]  # nothing lost, nothing run twice, nothing rerun
    done = completed_trials(again)
    assert sorted(done) == [0, 1, 2, 3]
    assert done[2].state.name == "FAIL" and done[2].user_attrs["reason"] == "fold 1: diverged"
    for idx in (0, 1, 3):
        assert done[idx].params == sample_params(SPACE, 0, idx)
        assert [done[idx].user_attrs[f"fold_{i}"] for i in range(2)] == [float(idx), 2.0 * idx]
    assert len(study.get_trials()) == len(again.get_trials())


def test_batched_study_keeps_every_claimed_trials_heartbeat_fresh(tmp_path):
    import time

    import optuna

    from regen_bench.tuning import run_study_batched

    storage = open_storage(None, tmp_path / "journal.log")
    seen = []

    def objective(entries):
        study = optuna.load_study(study_name="s", storage=storage)

        def beats():
            return {t.user_attrs["trial_index"]: t.user_attrs["heartbeat"]
                    for t in study.get_trials() if t.state.name == "RUNNING"}

        first = beats()
        time.sleep(0.6)
        seen.append((first, beats()))
        return [{"value": float(idx), "folds": [float(idx)]} for _, idx in entries]

    run_study_batched(storage, "s", SPACE, 3, seed=0, objective=objective, heartbeat_interval=0.1)
    (first, later), = seen
    assert sorted(first) == sorted(later) == [0, 1, 2]
    assert all(later[i] > first[i] for i in first), "a claimed trial's heartbeat went stale"


def test_a_sub_space_draws_the_same_values_for_its_parameters():
    """The classifier searches lr and dropout only, with the values the RWAE's trial of the same index gets."""
    from regen_bench.tuning.space import CLASSIFIER_PARAMS, parse_space, restrict_space, sample_params

    full = {"latent_dim": {"low": 5, "high": 20, "type": "int"}, "lam": {"low": 0.0, "high": 10.0},
            "lr": {"low": 1e-4, "high": 1e-1}, "dropout": {"low": 0.0, "high": 0.75}}
    for i in range(4):
        a = sample_params(parse_space(full), 3, i)
        b = sample_params(parse_space(restrict_space(full, CLASSIFIER_PARAMS)), 3, i)
        assert set(b) == {"lr", "dropout"} and all(a[k] == b[k] for k in b)
