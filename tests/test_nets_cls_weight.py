"""``model.cls_weight``: the weight of the MTL RWAE's CEL in eq. 3.2 (default 1, the thesis).

The weighted loss is recon + lam * MMD + w * CEL on every path (solo, batched), the reported
``cel`` stays the unweighted term, the sidecar and the stage keys stay as they were at w = 1,
and the loss shares weigh the CEL by w.
"""

import dataclasses
import math

import numpy as np
import pytest
import torch

from regen_bench.nets import Member, NetParams, TrainConfig, load_model, save_model, train_members, train_rwae
from regen_bench.nets.rwae import RWAE
from regen_bench.nets.toy import make_toy_set
from regen_bench.tuning.refit import loss_shares

torch.set_num_threads(1)
D, K = 6, 3


def _batch(seed=0):
    s = make_toy_set(np.random.default_rng(seed), 12, 9, D, K, min_steps=5)
    x = torch.as_tensor(s.x, dtype=torch.float32).transpose(0, 1)
    return x, torch.as_tensor(s.mask).transpose(0, 1), torch.as_tensor(s.targets, dtype=torch.int64).transpose(0, 1)


def _terms(model, x, m, y):
    model.eval()
    torch.manual_seed(4)  # the encoder's samples: the same draws for both models
    with torch.no_grad():
        return model.compute_loss_tm(x, m, y, sample=True, prior_eps_generator=torch.Generator().manual_seed(3))[0]


def test_the_weight_multiplies_the_cel_alone():
    x, m, y = _batch()
    torch.manual_seed(0)
    plain = RWAE(D, 3, 8, K, 0.0, lam=2.0, recon="sum")
    weighted = RWAE(D, 3, 8, K, 0.0, lam=2.0, recon="sum", cls_weight=7.5)
    weighted.load_state_dict(plain.state_dict())
    a, b = _terms(plain, x, m, y), _terms(weighted, x, m, y)
    for term in ("recon", "mmd", "cel"):  # the terms are the same numbers; cel is reported unweighted
        torch.testing.assert_close(a[term], b[term])
    torch.testing.assert_close(a["loss"], a["recon"] + 2.0 * a["mmd"] + a["cel"])
    torch.testing.assert_close(b["loss"], b["recon"] + 2.0 * b["mmd"] + 7.5 * b["cel"])
    assert float(b["loss"] - a["loss"]) == pytest.approx(6.5 * float(a["cel"]), rel=1e-5)


def test_sidecar_keeps_eq_3_2_and_round_trips_a_weight(tmp_path):
    assert "cls_weight" not in RWAE(D, 3, 8, K).config  # checkpoints of the thesis model are unchanged
    model = RWAE(D, 3, 8, K, cls_weight=4.0)
    save_model(model, tmp_path / "m.pt")
    back = load_model(tmp_path / "m.pt")
    assert back.cls_weight == 4.0 and back.config["cls_weight"] == 4.0
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="model.cls_weight"):
            RWAE(D, 3, 8, K, cls_weight=bad)


def test_a_weighted_member_equals_its_solo_fit():
    tr = make_toy_set(np.random.default_rng(1), 30, 10, D, K, min_steps=5)
    va = make_toy_set(np.random.default_rng(2), 12, 10, D, K, min_steps=5)
    cfg = TrainConfig(epochs=4, batch_size=10)
    params = [NetParams(latent_dim=3, hidden=8, lr=1e-2, dropout=0.1, cls_weight=w) for w in (5.0, 5.0)]
    members = [Member(p, 20 + j, tr, va, f"m{j}") for j, p in enumerate(params)]
    batched = train_members("rwae", members, cfg, n_classes=K)
    for mem, b in zip(members, batched):
        solo = train_rwae(tr, va, mem.params, dataclasses.replace(cfg, seed=mem.seed), n_classes=K)
        for hb, hs in zip(b.history, solo.history):
            for k in ("loss", "recon", "mmd", "cel"):
                assert hb[k] == pytest.approx(hs[k], rel=1e-4, abs=1e-5), (k, hb, hs)
    # and the weight changes the fit (the loss it minimises is another one)
    plain = train_rwae(tr, va, dataclasses.replace(params[0], cls_weight=1.0), dataclasses.replace(cfg, seed=20),
                       n_classes=K)
    assert plain.history[-1]["cel"] != pytest.approx(batched[0].history[-1]["cel"], rel=1e-3)
    with pytest.raises(ValueError, match="must agree"):  # one weight per stack
        train_members("rwae", [members[0], dataclasses.replace(
            members[1], params=dataclasses.replace(params[1], cls_weight=2.0))], cfg, n_classes=K)


def test_loss_shares_weigh_the_cel():
    rows = [{"epoch": 0, "split": "train", "recon": 6.0, "mmd": 1.0, "cel": 1.0},
            {"epoch": 1, "split": "train", "recon": 2.0, "mmd": 0.5, "cel": 1.0}]
    assert loss_shares(rows, 2.0)["first"] == pytest.approx({"recon": 6 / 9, "mmd": 2 / 9, "cel": 1 / 9})
    weighted = loss_shares(rows, 2.0, cls_weight=4.0)
    assert weighted["first"] == pytest.approx({"recon": 0.5, "mmd": 2 / 12, "cel": 4 / 12})
    assert weighted["last"] == pytest.approx({"recon": 2 / 7, "mmd": 1 / 7, "cel": 4 / 7})


def _spec(overrides):
    from test_conf import _compose, _strip_hydra

    from regen_bench.app import spec_from_config

    return spec_from_config(_strip_hydra(_compose(overrides)))


def test_the_weight_enters_the_mtl_key_only():
    from regen_bench.stages import search_key

    def keys(spec):
        return {role: search_key(spec, role, "data-key", "prep-fp") for role in ("mtl", "classifier", "rwae")}

    base = _spec(["model=mtl_rwae"])
    config = {**base.extra["config"], "model": {k: v for k, v in base.extra["config"]["model"].items()
                                                if k != "cls_weight"}}
    before = dataclasses.replace(base, extra={**base.extra, "config": config})  # the config before the option
    one = _spec(["model=mtl_rwae", "model.cls_weight=1"])
    ten = _spec(["model=mtl_rwae", "model.cls_weight=10"])
    assert keys(before) == keys(base) == keys(one)
    assert keys(ten)["mtl"] != keys(base)["mtl"]
    assert {r: k for r, k in keys(ten).items() if r != "mtl"} == {r: k for r, k in keys(base).items() if r != "mtl"}
    for bad in ("0", "-2", "heavy"):
        with pytest.raises(ValueError, match="model.cls_weight"):
            _spec(["model=mtl_rwae", f"model.cls_weight={bad}"])
