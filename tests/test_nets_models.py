"""RWAE / MTL RWAE / classifier: shapes, causality, online == offline, fused == autograd."""

import numpy as np
import pytest
import torch

from regen_bench.nets import RWAE, Classifier, load_model, save_model
from regen_bench.nets.io import sidecar_path
from regen_bench.nets.layers import make_dropout_mask, run_encoder_recurrence, run_encoder_reference

torch.set_num_threads(1)

D, DZ, K = 9, 4, 3


def _models():
    torch.manual_seed(0)
    return {"rwae": RWAE(D, DZ, 16, 0, 0.2), "mtl": RWAE(D, DZ, 16, K, 0.2),
            "cl": Classifier(D, K, 16, 0.2)}


def _x(n_seq=3, n_steps=12, seed=0):
    return np.random.default_rng(seed).standard_normal((n_seq, n_steps, D)).astype(np.float32)


def test_shapes():
    m = _models()
    x = _x()
    for name in ("rwae", "mtl"):
        net = m[name]
        assert net.encode(x).shape == (3, 12, DZ) and net.encode(x[0]).shape == (12, DZ)
        assert net.encode(x).dtype == np.float64
        assert net.reconstruct(x).shape == x.shape
        assert net.decode_sequence(net.encode(x[0])).shape == (12, D)
        assert net.decode_sequence(net.encode(x)).shape == (3, 12, D)
        out = net.forward_tm(torch.from_numpy(x).transpose(0, 1))
        assert out["z"].shape == out["z_prior"].shape == (12, 3, DZ)
        assert out["x_hat"].shape == (12, 3, D)
    assert m["mtl"].predict_proba(x).shape == (3, 12, K)
    np.testing.assert_allclose(m["mtl"].predict_proba(x).sum(-1), 1.0, rtol=1e-5)
    assert m["cl"].predict_proba(x).shape == (3, 12, K)
    assert m["cl"].predict_proba(x[1]).shape == (12, K)
    with pytest.raises(ValueError, match="n_steps"):
        m["rwae"].encode(np.zeros((5, D + 1)))
    with pytest.raises(ValueError, match="MTL"):
        m["rwae"].predict_proba(x)


@pytest.mark.parametrize("name", ["rwae", "mtl", "cl"])
def test_causality_changing_x_t_never_changes_earlier_outputs(name):
    net = _models()[name]
    x = _x()
    x2 = x.copy()
    t0 = 7
    x2[:, t0] += 5.0
    x2[:, t0 + 2:] = -3.0
    if name == "cl":
        a, b = net.predict_proba(x), net.predict_proba(x2)
    else:
        a = np.concatenate([net.encode(x), net.reconstruct(x)], -1)
        b = np.concatenate([net.encode(x2), net.reconstruct(x2)], -1)
        if name == "mtl":
            a = np.concatenate([a, net.predict_proba(x)], -1)
            b = np.concatenate([b, net.predict_proba(x2)], -1)
    np.testing.assert_array_equal(a[:, :t0], b[:, :t0])
    assert not np.allclose(a[:, t0], b[:, t0])
    if name != "cl":
        # training mode (sampling + dropout): same seed, same eps; still causal
        net.train()
        outs = []
        for xx in (x, x2):
            torch.manual_seed(5)
            o = net.forward_tm(torch.from_numpy(xx).transpose(0, 1))
            outs.append(torch.cat([o["z"], o["z_prior"], o["x_hat"]], -1))
        torch.testing.assert_close(outs[0][:t0], outs[1][:t0], rtol=0, atol=0)


@pytest.mark.parametrize("name", ["rwae", "mtl", "cl"])
def test_online_step_equals_whole_sequence(name):
    net = _models()[name].eval()
    x = _x(1, 20, seed=3)[0]
    state = net.initial_state()
    s0 = tuple(s.clone() for s in state) if isinstance(state, tuple) else state.clone()
    zs, ps = [], []
    for t in range(len(x)):
        z, probs, state = net.step(x[t], state)
        zs.append(z)
        ps.append(probs)
    again = net.initial_state()
    if name == "cl":
        assert zs[0] is None
        torch.testing.assert_close(again, s0)
        np.testing.assert_allclose(np.stack(ps), net.predict_proba(x), atol=1e-5)
        return
    np.testing.assert_allclose(np.stack(zs), net.encode(x), atol=1e-5)
    if name == "mtl":
        np.testing.assert_allclose(np.stack(ps), net.predict_proba(x), atol=1e-5)
    else:
        assert ps[0] is None
    # the deterministic reconstruction decodes the deterministic encoding
    np.testing.assert_allclose(net.decode_sequence(net.encode(x)), net.reconstruct(x), atol=1e-5)


def test_online_step_does_not_mutate_state_or_switch_mode():
    net = _models()["mtl"].eval()
    state = net.initial_state()
    _, _, s1 = net.step(np.ones(D), state)
    assert (state == 0).all() and not (s1 == 0).all()
    assert not net.training


@pytest.mark.parametrize("drop", [False, True])
def test_fused_recurrence_matches_autograd_reference(drop):
    g = torch.Generator().manual_seed(0)
    T, N, H, Z = 7, 5, 6, 3
    # weights of a trained-model scale (unit-variance weights make the 7-step
    # recurrence chaotic and finite differences meaningless)
    args = [(0.5 * torch.randn(s, dtype=torch.double, generator=g)).requires_grad_()
            for s in ((T, N, H), (H, Z), (2 * Z, H), (2 * Z,))]
    eps = torch.randn(T, N, Z, dtype=torch.double, generator=g)
    torch.manual_seed(1)
    dm = make_dropout_mask((T, N, H), 0.3, torch.double, "cpu") if drop else None
    fused = run_encoder_recurrence(*args, eps, dm)
    ref = run_encoder_reference(*args, eps, dm)
    torch.testing.assert_close(fused, ref)
    w = torch.randn(T, N, Z, dtype=torch.double, generator=g)
    gf = torch.autograd.grad((fused * w).sum(), args)
    gr = torch.autograd.grad((ref * w).sum(), args)
    for a, b in zip(gf, gr):
        torch.testing.assert_close(a, b)
    assert torch.autograd.gradcheck(
        lambda *a: run_encoder_recurrence(*a, eps, dm), args)


def test_whole_model_fused_and_reference_give_same_loss_and_grads():
    torch.manual_seed(0)
    net = RWAE(D, DZ, 16, K, 0.2).train()
    x = torch.from_numpy(_x(4, 10)).transpose(0, 1)
    mask = torch.ones(10, 4, dtype=torch.bool)
    y = torch.randint(0, K, (10, 4))
    res = []
    for fused in (True, False):
        net.use_fused = net.fused_mmd = fused
        torch.manual_seed(3)
        terms, _ = net.compute_loss_tm(x, mask, y)
        grads = torch.autograd.grad(terms["loss"], list(net.parameters()))
        res.append((terms["loss"].detach(), grads))
    torch.testing.assert_close(res[0][0], res[1][0])
    for a, b in zip(res[0][1], res[1][1]):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


def test_dropout_mask_rate_and_mean():
    torch.manual_seed(0)
    m = make_dropout_mask((200, 500), 0.3, torch.float32, "cpu")
    assert abs(float((m == 0).float().mean()) - 0.3) < 0.01
    assert abs(float(m.mean()) - 1.0) < 0.02
    assert set(torch.unique(m).tolist()) <= {0.0, float(m.max())}


@pytest.mark.parametrize("name", ["rwae", "mtl", "cl"])
def test_save_load_roundtrip_without_pickles(tmp_path, name):
    net = _models()[name].eval()
    path = save_model(net, tmp_path / "sub" / "model.pt")
    assert sidecar_path(path).is_file()
    torch.load(path, weights_only=True)  # plain tensors only
    back = load_model(path)
    assert type(back) is type(net) and not back.training
    x = _x()
    np.testing.assert_array_equal(back.predict_proba(x) if name != "rwae" else back.encode(x),
                                  net.predict_proba(x) if name != "rwae" else net.encode(x))
    with pytest.raises(ValueError, match="sidecar"):
        load_model(tmp_path / "missing.pt")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_forward_matches_cpu():
    net = _models()["mtl"].eval()
    x = _x()
    cpu = net.encode(x)
    np.testing.assert_allclose(net.to("cuda").encode(x), cpu, atol=1e-4)


def test_eval_mode_context_switches_only_when_a_submodule_trains():
    """The per-step guard: eval inside; a training module comes back training; a module whose
    submodules are all in eval mode is not touched (no ``train`` call); a mixed one ends in eval
    mode, as ``module.train(False)`` leaves it."""
    from regen_bench.nets.rwae import _eval_mode

    net = RWAE(6, latent_dim=3, hidden=8, n_classes=2)
    net.train()
    with _eval_mode(net):
        assert not any(m.training for m in net.modules())
    assert all(m.training for m in net.modules())
    net.eval()
    calls = []
    net.train = lambda mode=True: calls.append(mode)  # an instance attribute shadows Module.train
    with _eval_mode(net):
        pass
    assert calls == []
    del net.train
    next(iter(net.children())).train()  # mixed: the root in eval mode, one child training
    with _eval_mode(net):
        assert not any(m.training for m in net.modules())
    assert not any(m.training for m in net.modules())
