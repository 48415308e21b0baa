"""Training: masking, determinism, overfitting, quick learning, failures, early stopping."""

import math

import numpy as np
import pytest
import torch

from regen_bench.nets import (RWAE, Classifier, NetParams, SequenceSet, TrainConfig,
                              evaluate_classifier, evaluate_rwae, limit_threads,
                              train_classifier, train_rwae)
from regen_bench.nets.toy import make_toy_set

torch.set_num_threads(1)


def test_sequence_set_validates_and_pads():
    s = SequenceSet.from_sequences([np.ones((3, 2)), np.ones((5, 2))],
                                   [np.zeros(3, int), np.ones(5, int)])
    assert s.x.shape == (2, 5, 2) and s.mask.sum() == 8 and list(s.lengths) == [3, 5]
    with pytest.raises(ValueError, match="mask"):
        SequenceSet(np.zeros((2, 4, 3)), np.ones((2, 5), bool))
    with pytest.raises(ValueError, match="targets"):
        SequenceSet(np.zeros((2, 4, 3)), np.ones((2, 4), bool), np.zeros((2, 3), int))
    # garbage (even NaN) on padding is allowed and zeroed
    x = np.zeros((1, 3, 2))
    x[0, 2] = np.nan
    assert np.isfinite(SequenceSet(x, np.array([[True, True, False]])).x).all()
    with pytest.raises(ValueError, match="non-finite"):
        SequenceSet(x, np.ones((1, 3), bool))


def test_mask_removes_padded_steps_from_every_loss_term():
    torch.manual_seed(0)
    net = RWAE(6, 3, 16, 3, 0.2).train()
    rng = np.random.default_rng(0)
    T, N = 9, 5
    x = torch.from_numpy(rng.standard_normal((T, N, 6)).astype(np.float32))
    y = torch.from_numpy(rng.integers(0, 3, (T, N)))
    mask = torch.ones(T, N, dtype=torch.bool)
    mask[5:, 0] = False
    mask[2:, 3] = False
    mask[7:, :] = False
    x2, y2 = x.clone(), y.clone()
    x2[~mask] = torch.from_numpy(rng.uniform(-1e3, 1e3, (int((~mask).sum()), 6)).astype(np.float32))
    y2[~mask] = 2
    terms = []
    for xx, yy in ((x, y), (x2, y2)):
        torch.manual_seed(7)
        t, _ = net.compute_loss_tm(xx, mask, yy, torch.tensor([1.0, 2.0, 0.5]))
        terms.append(t)
    for k in ("loss", "recon", "mmd", "cel"):
        torch.testing.assert_close(terms[0][k], terms[1][k], rtol=0, atol=0)
    # the padded steps also get no gradient
    xg = x2.clone().requires_grad_()
    torch.manual_seed(7)
    t, _ = net.compute_loss_tm(xg, mask, y2)
    t["loss"].backward()
    assert (xg.grad[~mask] == 0).all() and xg.grad[mask].abs().sum() > 0


def test_evaluate_ignores_padding_content():
    data = make_toy_set(np.random.default_rng(0), 12, 10, 6, 3, min_steps=4)
    torch.manual_seed(0)
    net = RWAE(6, 3, 16, 3, 0.1)
    x = data.x.copy()
    x[~data.mask] = 50.0
    a = evaluate_rwae(net, data)
    b = evaluate_rwae(net, SequenceSet(x, data.mask, data.targets))
    assert a == b and set(a) == {"loss", "recon", "recon_mse", "mmd", "cel", "accuracy"}
    assert evaluate_rwae(net, data) == a  # deterministic


def test_same_seed_same_losses_different_seed_different():
    data = make_toy_set(np.random.default_rng(1), 30, 12, 8, 3, min_steps=6)
    val = make_toy_set(np.random.default_rng(2), 10, 12, 8, 3)
    cfg = TrainConfig(epochs=3, batch_size=8, seed=4)
    p = NetParams(latent_dim=4, hidden=16, lr=3e-3, dropout=0.2)
    h1 = train_rwae(data, val, p, cfg, n_classes=3).history
    h2 = train_rwae(data, val, p, cfg, n_classes=3).history
    h3 = train_rwae(data, val, p, TrainConfig(epochs=3, batch_size=8, seed=5), n_classes=3).history
    assert h1 == h2
    assert h1 != h3
    assert {(h["epoch"], h["split"]) for h in h1} == {(e, s) for e in range(3)
                                                     for s in ("train", "val")}
    c1 = train_classifier(data, val, p, cfg, 3).history
    assert c1 == train_classifier(data, val, p, cfg, 3).history
    assert math.isnan(c1[0]["recon"]) and math.isnan(c1[0]["mmd"])


def test_tiny_models_overfit_tiny_set():
    data = make_toy_set(np.random.default_rng(3), 6, 10, 6, 3, noise=0.05)
    p = NetParams(latent_dim=4, hidden=32, lr=1e-2, dropout=0.0, lam=0.1)
    cfg = TrainConfig(epochs=250, batch_size=6, seed=0)
    res = train_rwae(data, None, p, cfg, n_classes=3)
    assert res.status == "done"
    ev = evaluate_rwae(res.model, data)
    var = float(data.x[data.mask].var())
    assert ev["recon_mse"] < 0.05 * var
    assert ev["accuracy"] == 1.0
    cl = train_classifier(data, None, p, TrainConfig(epochs=80, batch_size=6, seed=0), 3)
    assert evaluate_classifier(cl.model, data)["accuracy"] == 1.0


def test_quick_mtl_training_learns_toy_data():
    """45 DOFs, 4 classes of sinusoid families, variable lengths (padding)."""
    rng = np.random.default_rng(10)
    train = make_toy_set(rng, 120, 30, 45, 4, noise=0.2, min_steps=15)
    val = make_toy_set(rng, 40, 30, 45, 4, noise=0.2, min_steps=15)
    test = make_toy_set(rng, 60, 30, 45, 4, noise=0.2, min_steps=15)
    p = NetParams(latent_dim=8, hidden=64, lr=5e-3, dropout=0.1, lam=1.0)
    res = train_rwae(train, val, p, TrainConfig(epochs=25, batch_size=40, seed=0), n_classes=4)
    assert res.status == "done", res.reason
    assert 0 <= res.best_epoch < 25
    ev = evaluate_rwae(res.model, test)
    var = float(test.x[test.mask].var())
    assert ev["accuracy"] > 0.6          # chance: 0.25
    assert ev["recon_mse"] < 0.5 * var
    assert ev["loss"] == pytest.approx(ev["recon"] + p.lam * ev["mmd"] + ev["cel"], rel=1e-5)
    assert ev["recon_mse"] == pytest.approx(ev["recon"] / train.n_dofs, rel=1e-6)  # model.recon=sum
    val_losses = [h["loss"] for h in res.history if h["split"] == "val"]
    assert res.best_val_loss == pytest.approx(min(val_losses))
    assert evaluate_rwae(res.model, val)["loss"] == pytest.approx(res.best_val_loss, rel=1e-5)
    # the separate classifier on the same data
    cl = train_classifier(train, val, p, TrainConfig(epochs=15, batch_size=40, seed=0), 4)
    assert evaluate_classifier(cl.model, test)["accuracy"] > 0.6


def test_weighted_training_loss_uses_weights():
    data = make_toy_set(np.random.default_rng(4), 10, 8, 5, 3)
    torch.manual_seed(0)
    net = RWAE(5, 3, 8, 3, 0.0)
    a = evaluate_rwae(net, data)
    b = evaluate_rwae(net, data, class_weights=np.ones(3))
    c = evaluate_rwae(net, data, class_weights=np.array([3.0, 3.0, 3.0]))
    assert a == b
    assert c["cel"] == pytest.approx(3 * a["cel"], rel=1e-5)
    with pytest.raises(ValueError, match="class_weights"):
        evaluate_rwae(net, data, class_weights=np.ones(4))


def test_diverging_run_is_recorded_not_raised(monkeypatch):
    data = make_toy_set(np.random.default_rng(5), 16, 8, 5, 3)
    orig = RWAE.compute_loss_tm
    calls = {"n": 0}

    def poisoned(self, *a, **k):
        terms, out = orig(self, *a, **k)
        calls["n"] += 1
        if self.training and calls["n"] > 5:
            terms["loss"] = terms["loss"] * float("nan")
        return terms, out

    monkeypatch.setattr(RWAE, "compute_loss_tm", poisoned)
    res = train_rwae(data, data, NetParams(latent_dim=3, hidden=8),
                     TrainConfig(epochs=20, batch_size=4, seed=0), n_classes=3)
    assert res.status == "failed" and "non-finite" in res.reason
    assert res.best_epoch == 0 and math.isfinite(res.best_val_loss)
    assert isinstance(res.model, RWAE) and not res.model.training
    assert all(torch.isfinite(p).all() for p in res.model.parameters())


def test_early_stopping_with_patience():
    data = make_toy_set(np.random.default_rng(6), 12, 8, 5, 3)
    p = NetParams(latent_dim=3, hidden=8, lr=0.0)  # no progress: stops after patience
    res = train_rwae(data, data, p, TrainConfig(epochs=50, batch_size=6, patience=2))
    epochs = {h["epoch"] for h in res.history}
    assert max(epochs) == 3 and res.best_epoch == 0
    res = train_classifier(data, None, p, TrainConfig(epochs=4, batch_size=6, patience=None), 3)
    assert max(h["epoch"] for h in res.history) == 3


def test_bad_inputs_raise_value_errors():
    data = make_toy_set(np.random.default_rng(7), 6, 8, 5, 3)
    with pytest.raises(ValueError, match="n_classes"):
        train_rwae(data, None, NetParams(), TrainConfig(epochs=1), n_classes=2)
    with pytest.raises(ValueError, match="targets"):
        train_classifier(SequenceSet(data.x, data.mask), None, NetParams(), TrainConfig(epochs=1), 3)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA"):
            train_rwae(data, None, NetParams(), TrainConfig(epochs=1, device="cuda"))


def test_limit_threads_returns_previous():
    torch.set_num_threads(2)
    assert limit_threads(1) == 2
    assert torch.get_num_threads() == 1
    assert limit_threads(3) == 1
    assert torch.get_num_threads() == 3
    torch.set_num_threads(1)


def test_with_real_synthetic_generator_if_available():
    """Both agents' sequences through one MTL RWAE (thesis 4.2.1) on the project's generator."""
    data_mod = pytest.importorskip("regen_bench.data")
    if not hasattr(data_mod, "prepare_dataset") or not hasattr(data_mod, "load_dataset"):
        pytest.skip("regen_bench.data.prepare_dataset not available yet")
    ds = data_mod.load_dataset("synthetic", seed=0, n_recordings=48)
    prep = data_mod.prepare_dataset(ds, "segw", n_folds=0, seed=0)

    def both_agents(idx):
        obs, ctl, tgt = prep.subset_arrays(idx)
        return SequenceSet.from_sequences(obs + ctl, tgt + tgt)

    train, test = both_agents(prep.train_idx), both_agents(prep.test_idx)
    assert train.n_dofs == 45
    res = train_rwae(train, test, NetParams(latent_dim=8, lr=5e-3, dropout=0.1),
                     TrainConfig(epochs=30, seed=0), n_classes=prep.n_classes,
                     class_weights=prep.class_weights)
    assert res.status == "done", res.reason
    ev = evaluate_rwae(res.model, test, prep.class_weights)
    assert ev["recon_mse"] < 0.25 * float(test.x[test.mask].var())
    first_val = next(h["loss"] for h in res.history if h["split"] == "val")
    assert res.best_val_loss < first_val


def test_progress_bar_and_history_terms(capsys):
    data = make_toy_set(np.random.default_rng(8), 8, 6, 5, 3)
    train_rwae(data, None, NetParams(latent_dim=3, hidden=8), TrainConfig(epochs=2, batch_size=4, progress=False))
    assert "toy-bar" not in capsys.readouterr().err
    res = train_rwae(data, None, NetParams(latent_dim=3, hidden=8),
                     TrainConfig(epochs=2, batch_size=4, progress=True, desc="toy-bar"))
    bar = capsys.readouterr().err
    assert "toy-bar" in bar and "loss=" in bar and "/2 " in bar, bar
    assert [h["split"] for h in res.history] == ["train", "train"]
    assert all(math.isnan(h["cel"]) and math.isfinite(h["mmd"]) for h in res.history)
    assert res.seconds > 0


@pytest.mark.skipif(not __import__("os").environ.get("REGEN_TEST_COMPILE"),
                    reason="torch.compile build takes 10-40 s; set REGEN_TEST_COMPILE=1")
def test_compiled_mmd_kernel_matches_eager():
    g = torch.Generator().manual_seed(0)
    q = torch.randn(6, 8, 4, generator=g, requires_grad=True)
    p = torch.randn(6, 8, 4, generator=g, requires_grad=True)
    from regen_bench.nets.losses import compute_mmd_per_step
    a = compute_mmd_per_step(q, p)
    b = compute_mmd_per_step(q, p, compiled=True)
    torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)
    ga = torch.autograd.grad(a.sum(), (q, p))
    gb = torch.autograd.grad(b.sum(), (q, p))
    for x, y in zip(ga, gb):
        torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-4)
    data = make_toy_set(np.random.default_rng(9), 8, 6, 5, 3)
    res = train_rwae(data, None, NetParams(latent_dim=3, hidden=8),
                     TrainConfig(epochs=2, batch_size=4, compile=True))
    assert res.status == "done" and not res.model.compile_kernels
