"""Batched training: every member equals the model trained alone (CPU, same seeds).

Tolerance: loss curves within rtol 1e-4 / atol 1e-5 and final weights within
atol 2e-5 (float32; the members' matmuls run as batched matmuls over padded
shapes, so results differ from the solo fit's by rounding only, ~1e-7 here).
"""

import dataclasses
import math

import numpy as np
import pytest
import torch

from regen_bench.nets import (Member, NetParams, SequenceSet, TrainConfig, train_classifier,
                              train_members, train_rwae)
from regen_bench.nets.batched import compute_member_losses, draw_noise, pad_params, unpad_params
from regen_bench.nets.rwae import RWAE
from regen_bench.nets.toy import make_toy_set

torch.set_num_threads(1)
D, K, H = 6, 3, 8
WEIGHTS = [1.0, 2.0, 0.5]


def _sets():
    rng = np.random.default_rng(0)
    tr_a = make_toy_set(rng, 50, 12, D, K, min_steps=6)
    tr_b = make_toy_set(rng, 37, 10, D, K, min_steps=5)
    va_a = make_toy_set(rng, 23, 12, D, K, min_steps=6)
    va_b = make_toy_set(rng, 15, 11, D, K, min_steps=6)
    return tr_a, tr_b, va_a, va_b


def _blow_up(s: SequenceSet, row: int) -> SequenceSet:
    """A finite but huge frame: its squared reconstruction error overflows to inf."""
    x = s.x.copy()
    x[row, 0, 0] = 1e20
    return SequenceSet(x, s.mask, s.targets)


def _members(kind):
    tr_a, tr_b, va_a, va_b = _sets()
    p = dict(hidden=H)
    ms = [Member(NetParams(latent_dim=3, lam=1.0, lr=3e-3, dropout=0.2, **p), 11, tr_a, va_a, "a"),
          Member(NetParams(latent_dim=5, lam=2.0, lr=3e-2, dropout=0.0, **p), 12, tr_b, va_b, "b"),
          Member(NetParams(latent_dim=4, lam=0.5, lr=1e-3, dropout=0.5, **p), 13, tr_a, None, "c"),
          # fails in training (RWAE: one frame overflows the reconstruction; classifier: a
          # learning rate that overflows the logits to NaN); the others go on
          Member(NetParams(latent_dim=5, lr=1e-2 if kind == "rwae" else 1e38, dropout=0.1, **p), 14,
                 _blow_up(tr_b, 20), va_b, "d")]
    if kind == "rwae":  # fails in validation (the classifier never sees the input's scale)
        ms.append(Member(NetParams(latent_dim=2, lr=1e-2, dropout=0.3, **p), 15, tr_a,
                         _blow_up(va_a, 3), "e"))
    return ms


def _solo(kind, n_classes, m, cfg):
    c = dataclasses.replace(cfg, seed=m.seed)
    w = WEIGHTS if n_classes else None
    if kind == "classifier":
        return train_classifier(m.train, m.val, m.params, c, n_classes=n_classes, class_weights=w)
    return train_rwae(m.train, m.val, m.params, c, n_classes=n_classes, class_weights=w)


@pytest.mark.parametrize("kind,n_classes", [("rwae", 0), ("rwae", K), ("classifier", K)])
def test_each_member_equals_its_solo_fit(kind, n_classes):
    members = _members(kind)
    cfg = TrainConfig(epochs=8, batch_size=16, patience=0)
    batched = train_members(kind, members, cfg, n_classes=n_classes,
                            class_weights=WEIGHTS if n_classes else None)
    solos = [_solo(kind, n_classes, m, cfg) for m in members]
    for m, b, s in zip(members, batched, solos):
        assert (b.status, b.reason, b.best_epoch) == (s.status, s.reason, s.best_epoch), m.desc
        assert len(b.history) == len(s.history), m.desc
        for hb, hs in zip(b.history, s.history):
            assert (hb["epoch"], hb["split"]) == (hs["epoch"], hs["split"])
            for k in ("loss", "recon", "mmd", "cel"):
                if math.isnan(hs[k]):
                    assert math.isnan(hb[k]), (m.desc, k)
                else:
                    assert hb[k] == pytest.approx(hs[k], rel=1e-4, abs=1e-5), (m.desc, hb, hs)
        if s.status == "done":
            assert b.best_val_loss == pytest.approx(s.best_val_loss, rel=1e-4, abs=1e-5)
        sb, ss = b.model.state_dict(), s.model.state_dict()
        assert sb.keys() == ss.keys()
        for name in ss:
            torch.testing.assert_close(sb[name], ss[name], rtol=0, atol=2e-5, msg=f"{m.desc} {name}")
    # the mix covered what it should: failures in training and validation, early stops, no stop
    reasons = [r.reason for r in solos]
    assert any("training loss" in r for r in reasons)
    assert kind == "classifier" or any("validation loss" in r for r in reasons)
    lengths = {len(r.history) // (1 if m.val is None else 2) for m, r in zip(members, solos)
               if r.status == "done"}
    assert min(lengths) < cfg.epochs and len(lengths) > 1, lengths
    assert {r.status for r in solos} == {"done", "failed"}


def test_padded_latent_units_are_inert():
    torch.manual_seed(0)
    small, big = RWAE(D, 3, H, K, 0.2, 1.5), RWAE(D, 6, H, K, 0.2, 0.5)
    rng = np.random.default_rng(1)
    x = torch.from_numpy(rng.standard_normal((9, 2, 5, D)).astype(np.float32))
    mask = torch.ones(9, 2, 5, dtype=torch.bool)
    mask[6:, 0, 1] = False
    y = torch.from_numpy(rng.integers(0, K, (9, 2, 5)))
    leaves = [{k: v.requires_grad_() for k, v in pad_params(m.state_dict(), m.latent_dim, 6, K).items()}
              for m in (small, big)]
    p = {k: torch.stack([lv[k] for lv in leaves]) for k in leaves[0]}
    gens = [torch.Generator().manual_seed(s) for s in (5, 6)]
    noise = draw_noise([(0.2, 3), (0.2, 6)], [(9, 5), (9, 5)],
                       {"hidden": H, "n_classes": K, "d_max": 6}, True, gens, x)
    terms, _ = compute_member_losses(p, x, mask, y, None, noise, 6,
                                     torch.tensor([1.5, 0.5]), torch.tensor([6.0, 12.0]))
    terms["loss"].sum().backward()
    # the solo model draws the same numbers from the global stream with the same seed
    torch.manual_seed(5)
    solo, _ = small.train().compute_loss_tm(x[:, 0], mask[:, 0], y[:, 0])
    assert float(terms["loss"][0].detach()) == pytest.approx(float(solo["loss"].detach()), rel=1e-5)
    grads = {k: v.grad for k, v in leaves[0].items()}
    real = pad_params({k: torch.ones_like(v) for k, v in small.state_dict().items()}, 3, 6, K)
    for name, gr in grads.items():
        assert (gr[real[name] == 0] == 0).all(), name  # padded entries: exactly zero gradient
        assert gr[real[name] == 1].abs().sum() > 0, name
    back = unpad_params(pad_params(small.state_dict(), 3, 6, K), 3, 6, K)
    for name, w in small.state_dict().items():
        assert torch.equal(back[name], w)


def test_members_must_stack():
    tr_a, tr_b, _, _ = _sets()
    with pytest.raises(ValueError, match="hidden"):
        train_members("rwae", [Member(NetParams(hidden=8), 0, tr_a), Member(NetParams(hidden=9), 1, tr_b)],
                      TrainConfig(epochs=1))
    with pytest.raises(ValueError, match="no members"):
        train_members("rwae", [], TrainConfig(epochs=1))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_members_train_on_cuda():
    tr_a, tr_b, va_a, va_b = _sets()
    members = [Member(NetParams(latent_dim=3, hidden=H), 0, tr_a, va_a),
               Member(NetParams(latent_dim=5, hidden=H, dropout=0.3), 1, tr_b, va_b)]
    for kind, k in (("rwae", K), ("classifier", K)):
        res = train_members(kind, members, TrainConfig(epochs=2, batch_size=16, device="cuda"),
                            n_classes=k, class_weights=WEIGHTS)
        assert [r.status for r in res] == ["done", "done"]
        assert all(math.isfinite(r.best_val_loss) for r in res)
        assert next(res[0].model.parameters()).device.type == "cpu"
