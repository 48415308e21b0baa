"""tuning.refit_epochs: the refit stops where the search did; the search records its curves."""

import dataclasses
import json
import math

import numpy as np
import pytest

from regen_bench.tuning.refit import (best_epoch, compact_history, expand_history, loss_shares,
                                      refit_epoch_count)


def _history(val_losses, train_losses=None):
    train = train_losses or [10.0 - e for e in range(len(val_losses))]
    rows = []
    for e, (t, v) in enumerate(zip(train, val_losses)):
        rows.append({"epoch": e, "split": "train", "loss": t, "recon": math.nan, "mmd": math.nan, "cel": t})
        rows.append({"epoch": e, "split": "val", "loss": v, "recon": math.nan, "mmd": math.nan, "cel": v})
    return rows


def test_the_refit_epoch_equals_the_searchs_recorded_best_epoch_on_a_constructed_history():
    # three folds whose validation loss is lowest at epochs 2, 5 and 3 (the first of a tie at fold 2)
    folds = [_history([5, 3, 2, 2.5, 4, 6, 7]), _history([5, 4, 3, 2.5, 2.2, 2.0, 3.0]),
             _history([4, 3, 2.5, 1.5, 2, 1.5, 3])]
    best = [best_epoch(h) for h in folds]
    assert best == [2, 5, 3]
    assert refit_epoch_count(best, 7, "search") == 4  # the median best epoch 3 -> epochs 0..3
    assert refit_epoch_count(best, 7, "full") == 7
    assert refit_epoch_count([2, 3], 7, "search") == 4  # median 2.5 rounds up
    assert refit_epoch_count([], 7, "search") == 7 and refit_epoch_count([None, -1], 7, "search") == 7
    with pytest.raises(ValueError, match="tuning.refit_epochs"):
        refit_epoch_count(best, 7, "last")


def test_histories_round_trip_and_loss_shares():
    rows = [{"epoch": e, "split": s, "loss": 10.0 + e, "recon": 8.0, "mmd": 0.5 * e, "cel": 2.0}
            for e in range(3) for s in ("train", "val")]
    back = expand_history(json.loads(json.dumps(compact_history(rows))))
    assert sorted(back, key=lambda r: (r["split"], r["epoch"])) == sorted(rows, key=lambda r: (r["split"], r["epoch"]))
    shares = loss_shares(rows, lam=2.0)  # terms recon 8, lam * mmd = e, cel 2
    assert shares["first"] == pytest.approx({"recon": 0.8, "mmd": 0.0, "cel": 0.2})
    assert shares["last"] == pytest.approx({"recon": 8 / 12, "mmd": 2 / 12, "cel": 2 / 12})
    assert loss_shares([], 1.0) == {}


def _tiny_spec(tmp_path, *overrides):
    from test_conf import _compose, _strip_hydra

    from regen_bench.app import spec_from_config

    return spec_from_config(_strip_hydra(_compose(["model=cl", "profile=smoke", "profile.epochs=6",
                                                   "profile.max_recordings=16", f"paths.sweeps={tmp_path}",
                                                   *overrides])))


def test_the_search_stage_refits_for_the_chosen_trials_median_best_epoch(tmp_path):
    from regen_bench.cache import StageCache
    from regen_bench.cell import load_prepared, open_cell_storage
    from regen_bench.nets import limit_threads
    from regen_bench.stages import load_search, run_search_stage

    limit_threads(1)
    metas = {}
    for mode in ("search", "full"):  # two studies (named by their stage keys) with the same seeded trials
        spec = _tiny_spec(tmp_path, f"tuning.refit_epochs={mode}", "tuning.space.lr.low=0.05")
        _, prep, data_key = load_prepared(spec)
        storage = open_cell_storage(spec)
        hit, _ = run_search_stage(StageCache(tmp_path / "cache"), spec, "classifier", prep, data_key, storage)
        metas[mode] = meta = load_search(hit)[1]
        best = meta["best"]
        assert len(best["best_epochs"]) == spec.n_folds and all(0 <= e < 6 for e in best["best_epochs"])
        # every trial x fold's curves, both splits, with the validation-best epoch where they say it is
        for t in meta["trials"]:
            for f, e in enumerate(t["best_epochs"]):
                rows = [h for h in meta["search_history"] if h["trial"] == t["trial"] and h["fold"] == f]
                assert {h["split"] for h in rows} == {"train", "val"} and len(rows) == 12
                assert best_epoch(rows) == e
        expected = int(np.floor(np.median(best["best_epochs"]) + 0.5)) + 1 if mode == "search" else 6
        # search: the refit keeps its final epoch's weights (where the search stopped); full: its lowest training loss
        train = [h["loss"] for h in meta["history"]]
        kept = [expected - 1] if mode == "search" else [int(np.argmin(train))]
        assert meta["refit_epochs"] == {"mode": mode, "best_epochs": best["best_epochs"], "epochs": expected,
                                        "keep": "last" if mode == "search" else "best", "kept_epochs": kept}
        assert len(meta["history"]) == expected  # the refit's training rows, one per epoch it trained
    assert metas["search"]["trials"] == metas["full"]["trials"]


def test_refit_epochs_full_keeps_the_keys_it_had():
    from regen_bench.stages import search_key

    full = _tiny_spec("sweeps", "tuning.refit_epochs=full")
    config = json.loads(json.dumps(full.extra["config"]))
    del config["tuning"]["refit_epochs"]
    config["model"].pop("input")
    before = dataclasses.replace(full, extra={**full.extra, "config": config})  # the config before the options
    key = search_key(before, "classifier", "d", "p")
    assert search_key(full, "classifier", "d", "p") != key  # absent means the new default, search
    config["tuning"]["refit_epochs"] = "full"
    assert search_key(dataclasses.replace(full, extra={**full.extra, "config": config}), "classifier", "d", "p") \
        == search_key(full, "classifier", "d", "p")
    # model.input: absolute is the key it always had; displacement is another model
    assert search_key(_tiny_spec("sweeps", "tuning.refit_epochs=full", "model.input=absolute"),
                      "classifier", "d", "p") == search_key(full, "classifier", "d", "p")
    assert search_key(_tiny_spec("sweeps", "tuning.refit_epochs=full", "model.input=displacement"),
                      "classifier", "d", "p") != search_key(full, "classifier", "d", "p")


@pytest.mark.parametrize("kind,n_classes", [("classifier", 3), ("rwae", 3)])
def test_keep_last_returns_the_final_epochs_weights_solo_and_batched(kind, n_classes):
    """TrainConfig.keep="last" (the refit under tuning.refit_epochs=search): the model where training
    stopped, not the lowest training loss; batched members equal their solo fits."""
    import torch

    from regen_bench.nets import Member, NetParams, TrainConfig, train_classifier, train_members, train_rwae
    from regen_bench.nets.toy import make_toy_set

    torch.set_num_threads(1)
    tr = make_toy_set(np.random.default_rng(0), 24, 8, 5, n_classes, min_steps=4)
    params = NetParams(latent_dim=2, hidden=8, lr=0.3, dropout=0.2)  # a large step: a noisy training curve
    solo = train_classifier if kind == "classifier" else train_rwae
    runs = {keep: solo(tr, None, params, TrainConfig(epochs=5, batch_size=6, seed=3, keep=keep), n_classes=n_classes)
            for keep in ("best", "last")}
    train_loss = [h["loss"] for h in runs["best"].history]
    assert runs["best"].best_epoch == int(np.argmin(train_loss)) < 4  # the curve is not monotone here
    assert runs["last"].best_epoch == 4 and runs["last"].best_val_loss == pytest.approx(train_loss[-1])
    assert runs["last"].history == runs["best"].history  # the same training, another checkpoint kept
    differ = [not torch.equal(a, b) for a, b in zip(runs["best"].model.state_dict().values(),
                                                    runs["last"].model.state_dict().values())]
    assert any(differ)
    batched = train_members(kind, [Member(params, 3, tr, None, "m")],
                            TrainConfig(epochs=5, batch_size=6, keep="last"), n_classes=n_classes)[0]
    assert batched.best_epoch == 4
    for name, value in runs["last"].model.state_dict().items():
        torch.testing.assert_close(batched.model.state_dict()[name], value, rtol=0, atol=2e-5)
    with pytest.raises(ValueError, match="keep must be"):
        solo(tr, None, params, TrainConfig(epochs=2, keep="first"), n_classes=n_classes)
