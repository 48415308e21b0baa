"""Agent-specific RWAE input/output layers (model.agent_layers; thesis 5.2 "distinguish the two agents").

(a) equal DOFs with auto / never: the thesis's shared model, unchanged (golden values of the code
before agent layers existed, stage keys without the option); (b) unequal DOFs: shapes, training,
padded DOFs without influence, causal step == encode, save/load, batched == solo; (c) ``always``
with equal DOFs: two distinct layers; (d) all nine cells on buetepage_hr and the bad-input error.
"""

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from regen_bench.nets import (Member, NetParams, SequenceSet, TrainConfig, evaluate_rwae, load_model,
                              save_model, train_members, train_rwae)
from regen_bench.nets.agents import (AGENT_LAYER_MODES, compute_agent_recon_per_frame,
                                     resolve_agent_dofs)
from regen_bench.nets.rwae import RWAE
from regen_bench.nets.toy import make_toy_set
from regen_bench.validation import CHECKS

from _shared import require_shared

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
D_O, D_C, K, H, DZ = 5, 3, 3, 8, 3


def _digest(model) -> str:
    h = hashlib.sha256()
    for k, v in model.state_dict().items():
        h.update(k.encode())
        h.update(v.detach().cpu().numpy().tobytes())
    return h.hexdigest()[:16]


def _two_agent_set(seed: int, n: int = 24, steps: int = 10) -> SequenceSet:
    """n recordings: the observed agent's D_O-DOF and the controlled agent's D_C-DOF sequences."""
    rng = np.random.default_rng(seed)
    obs = make_toy_set(rng, n, steps, D_O, K, min_steps=5)
    ctl = make_toy_set(rng, n, steps, D_C, K, min_steps=5, pattern_seed=99)
    xs, ys, agents = [], [], []
    for i in range(n):
        t = int(obs.mask[i].sum())
        xs += [obs.x[i, :t], ctl.x[i, :t]]
        ys += [obs.targets[i, :t]] * 2
        agents += [0, 1]
    return SequenceSet.from_sequences(xs, ys, agents)


def _agent_model(n_classes=K, recon="sum", seed=0):
    torch.manual_seed(seed)
    return RWAE(D_O, DZ, H, n_classes, 0.1, 1.0, False, recon, agent_dofs=(D_O, D_C))


# ------------------------------------------------------------------ (a) unchanged
def test_resolve_agent_layers():
    assert resolve_agent_dofs("auto", 9, 9) is None and resolve_agent_dofs("never", 9, 9) is None
    assert resolve_agent_dofs("auto", 9, 7) == (9, 7) == resolve_agent_dofs("always", 9, 7)
    assert resolve_agent_dofs("always", 9, 9) == (9, 9)
    with pytest.raises(ValueError, match=r"model.agent_layers=never: .*9 observed and 7 controlled"):
        resolve_agent_dofs("never", 9, 7)
    with pytest.raises(ValueError, match="model.agent_layers: expected one of auto, always, never"):
        resolve_agent_dofs("sometimes", 9, 9)
    # the validation table allows exactly these values
    rule = next(c for c in CHECKS["model"] if getattr(c, "key", None) == "agent_layers")
    assert not rule.problems({"agent_layers": "always"}, "model.")
    assert rule.problems({"agent_layers": "off"}, "model.")
    assert AGENT_LAYER_MODES == ("auto", "always", "never")


def test_shared_model_equals_the_code_before_agent_layers():
    """Golden values of babce55's RWAE (before agent layers): keys, seeded parameters, outputs, training."""
    torch.manual_seed(0)
    m = RWAE(6, 3, 8, 3, 0.1, 1.0, False, "sum")
    assert list(m.state_dict()) == [
        "enc_x.weight", "enc_x.bias", "enc_z.weight", "enc_out.weight", "enc_out.bias", "prior.0.weight",
        "prior.0.bias", "prior.3.weight", "prior.3.bias", "head.0.weight", "head.0.bias", "head.3.weight",
        "head.3.bias", "decoder.0.weight", "decoder.0.bias", "decoder.3.weight", "decoder.3.bias"]
    assert _digest(m) == "f24e9504aa3dc30d"
    assert "agent_dofs" not in m.config  # the checkpoint sidecar is unchanged too
    x = np.linspace(-1, 1, 30, dtype=np.float32).reshape(5, 6)
    np.testing.assert_allclose(m.encode(x)[-1], [-0.220237, -0.417417, -0.524794], atol=2e-6)
    np.testing.assert_allclose(m.encode(x, agent=1), m.encode(x))  # a shared model ignores the agent
    np.testing.assert_allclose(m.reconstruct(x)[-1],
                               [0.206394, -0.273737, 0.228629, 0.043846, -0.147004, 0.423398], atol=2e-6)
    tr = make_toy_set(np.random.default_rng(0), 30, 10, 6, 3, min_steps=5)
    res = train_rwae(tr, None, NetParams(latent_dim=3, hidden=8, lr=1e-2, dropout=0.1, recon="mean"),
                     TrainConfig(epochs=3, batch_size=10, seed=5), n_classes=3)
    np.testing.assert_allclose([h["loss"] for h in res.history], [2.182124, 1.935051, 1.856168], rtol=1e-5)


def _spec(overrides):
    from test_conf import _compose, _strip_hydra

    from regen_bench.app import spec_from_config

    return spec_from_config(_strip_hydra(_compose(overrides)))


class _Prep:
    def __init__(self, d_o, d_c):
        self.observed, self.controlled = [np.zeros((4, d_o))], [np.zeros((4, d_c))]


@pytest.mark.parametrize("model,role", [("rwae_cl", "rwae"), ("mtl_rwae", "mtl")])
def test_equal_dofs_keep_their_stage_keys(model, role):
    from regen_bench.stages import model_agent_dofs, search_key

    def key(spec, prep):
        return search_key(spec, role, "data-key", "prep-fp", model_agent_dofs(spec, prep))

    base = _spec([f"model={model}"])
    config = json.loads(json.dumps(base.extra["config"]))
    del config["model"]["agent_layers"]  # the config the code before the option saw
    before = dataclasses.replace(base, extra={**base.extra, "config": config})
    equal = _Prep(9, 9)
    assert key(before, equal) == key(base, equal) == key(_spec([f"model={model}", "model.agent_layers=never"]),
                                                         equal)
    always = _spec([f"model={model}", "model.agent_layers=always"])
    assert key(always, equal) != key(base, equal)
    # unequal DOFs: auto and always are the same model, so one stage
    assert key(base, _Prep(9, 7)) == key(always, _Prep(9, 7))


# --------------------------------------------------------------- (b) unequal DOFs
def test_shapes_and_per_agent_widths():
    m = _agent_model()
    assert {k for k in m.state_dict() if "enc_x" in k or "dec" in k} == {
        "enc_x.0.weight", "enc_x.0.bias", "enc_x.1.weight", "enc_x.1.bias", "decoder.0.weight",
        "decoder.0.bias", "dec_out.0.weight", "dec_out.0.bias", "dec_out.1.weight", "dec_out.1.bias"}
    assert m.enc_x[0].weight.shape == (H, D_O) and m.enc_x[1].weight.shape == (H, D_C)
    assert m.dec_out[0].weight.shape == (D_O, H) and m.dec_out[1].weight.shape == (D_C, H)
    obs, ctl = np.ones((7, D_O)), np.ones((2, 7, D_C))
    assert m.encode(obs, agent=0).shape == (7, DZ) and m.encode(ctl, agent=1).shape == (2, 7, DZ)
    assert m.reconstruct(ctl, agent=1).shape == (2, 7, D_C)
    assert m.decode_sequence(m.encode(ctl, agent=1), agent=1).shape == (2, 7, D_C)
    assert m.predict_proba(obs, agent=0).shape == (7, K)
    with pytest.raises(ValueError, match="agent-specific layers"):
        m.encode(obs)
    with pytest.raises(ValueError, match=r"\(n_steps, 3\)"):
        m.encode(obs, agent=1)


def test_training_reduces_the_loss_and_recon_is_per_agent():
    tr, va = _two_agent_set(0), _two_agent_set(1)
    p = NetParams(latent_dim=DZ, hidden=H, lr=1e-2, dropout=0.1, agent_dofs=(D_O, D_C))
    res = train_rwae(tr, va, p, TrainConfig(epochs=25, batch_size=16, seed=3), n_classes=K)
    val = [h["loss"] for h in res.history if h["split"] == "val"]
    assert res.status == "done" and val[-1] < 0.7 * val[0]
    ev = evaluate_rwae(res.model, va)
    sse, count = 0.0, 0
    for a, d in enumerate((D_O, D_C)):  # per DOF over each agent's own DOFs
        rows = va.agents == a
        err = (res.model.reconstruct(va.x[rows, :, :d], agent=a) - va.x[rows, :, :d]) ** 2
        sse, count = sse + err[va.mask[rows]].sum(), count + va.mask[rows].sum() * d
    assert ev["recon_mse"] == pytest.approx(sse / count, rel=1e-6)
    with pytest.raises(ValueError, match="no agent ids"):
        train_rwae(SequenceSet(tr.x, tr.mask, tr.targets), None, p, TrainConfig(epochs=1), n_classes=K)


@pytest.mark.parametrize("recon", ["sum", "mean"])
def test_padded_dofs_have_no_influence_and_no_gradient(recon):
    m = _agent_model(recon=recon).train()
    data = _two_agent_set(2, n=6)
    x = torch.from_numpy(data.x.transpose(1, 0, 2).copy())
    mask = torch.from_numpy(data.mask.T.copy())
    y = torch.from_numpy(data.targets.T.copy())
    agents = torch.from_numpy(data.agents)
    noisy = x.clone()
    noisy[:, agents == 1, D_C:] = torch.randn(noisy[:, agents == 1, D_C:].shape) * 100
    losses = []
    for inp in (x, noisy):
        inp = inp.clone().requires_grad_()
        torch.manual_seed(7)  # same dropout and noise draws
        terms, _ = m.compute_loss_tm(inp, mask, y, agents=agents)
        terms["loss"].backward()
        losses.append(float(terms["loss"].detach()))
        assert torch.all(inp.grad[:, agents == 1, D_C:] == 0)
        assert inp.grad[:, agents == 1, :D_C].abs().sum() > 0
    assert losses[0] == losses[1]
    # the reconstruction term: each agent's own DOFs, sum or mean over them
    x_hat = torch.randn(x.shape)
    per = compute_agent_recon_per_frame(x, x_hat, agents, (D_O, D_C), recon)
    for j, a in enumerate(data.agents.tolist()):
        d = (D_O, D_C)[a]
        sq = ((x_hat[:, j, :d] - x[:, j, :d]) ** 2).sum(-1)
        torch.testing.assert_close(per[:, j], sq if recon == "sum" else sq / d)


def test_step_equals_encode_and_checkpoints_round_trip(tmp_path):
    tr = _two_agent_set(0, n=12)
    res = train_rwae(tr, None, NetParams(latent_dim=DZ, hidden=H, lr=1e-2, agent_dofs=(D_O, D_C)),
                     TrainConfig(epochs=2, batch_size=8, seed=1), n_classes=K)
    m = res.model
    xs = {0: tr.x[0, :8, :D_O], 1: tr.x[1, :8, :D_C]}
    for agent, x in xs.items():
        state, rows, probs = m.initial_state(), [], []
        for t in range(len(x)):
            z, p, state = m.step(x[t], state, agent=agent)
            rows.append(z)
            probs.append(p)
        np.testing.assert_allclose(np.stack(rows), m.encode(x, agent=agent), atol=1e-6)
        np.testing.assert_allclose(np.stack(probs), m.predict_proba(x, agent=agent), atol=1e-6)
        causal = x.copy()
        causal[5:] += 3.0  # later frames never change earlier encodings
        np.testing.assert_allclose(m.encode(causal, agent=agent)[:5], m.encode(x, agent=agent)[:5])
    save_model(m, tmp_path / "m.pt")
    back = load_model(tmp_path / "m.pt")
    assert back.agent_dofs == (D_O, D_C) and list(back.state_dict()) == list(m.state_dict())
    for agent, x in xs.items():
        np.testing.assert_array_equal(back.encode(x, agent=agent), m.encode(x, agent=agent))
        np.testing.assert_array_equal(back.reconstruct(x, agent=agent), m.reconstruct(x, agent=agent))


@pytest.mark.parametrize("n_classes", [0, K])
def test_batched_members_equal_solo_fits(n_classes):
    tr_a, tr_b, va = _two_agent_set(0), _two_agent_set(3, n=17), _two_agent_set(1)
    p = dict(hidden=H, agent_dofs=(D_O, D_C), recon="mean")
    members = [Member(NetParams(latent_dim=3, lr=1e-2, dropout=0.2, **p), 11, tr_a, va),
               Member(NetParams(latent_dim=2, lam=2.0, lr=3e-3, dropout=0.0, **p), 12, tr_b, None)]
    cfg = TrainConfig(epochs=3, batch_size=10)
    batched = train_members("rwae", members, cfg, n_classes=n_classes)
    for m, got in zip(members, batched):
        solo = train_rwae(m.train, m.val, m.params, dataclasses.replace(cfg, seed=m.seed), n_classes)
        np.testing.assert_allclose([h["loss"] for h in got.history], [h["loss"] for h in solo.history],
                                   rtol=1e-4, atol=1e-5)
        for k, v in solo.model.state_dict().items():
            torch.testing.assert_close(got.model.state_dict()[k], v, atol=2e-5, rtol=0)


# ------------------------------------------------------------ (c) always, equal DOFs
def test_always_gives_two_distinct_layers_with_equal_dofs():
    torch.manual_seed(0)
    m = RWAE(4, 2, 6, 0, agent_dofs=resolve_agent_dofs("always", 4, 4))
    assert len(m.enc_x) == len(m.dec_out) == 2
    assert not torch.equal(m.enc_x[0].weight, m.enc_x[1].weight)
    assert not torch.equal(m.dec_out[0].weight, m.dec_out[1].weight)
    x = np.linspace(-1, 1, 20).reshape(5, 4)
    assert not np.allclose(m.encode(x, agent=0), m.encode(x, agent=1))
    z = m.encode(x, agent=0)
    assert not np.allclose(m.decode_sequence(z, agent=0), m.decode_sequence(z, agent=1))


def test_the_pipeline_feeds_each_agent_through_its_own_layers():
    """Observed frames as agent 0; the robot's pose and the BIP's latent predictions as agent 1."""
    from regen_bench.pipeline import MtlPerception

    torch.manual_seed(1)
    net = RWAE(4, 2, 6, 3, agent_dofs=(4, 4))
    perception = MtlPerception(net)
    x = np.linspace(-1, 1, 20).reshape(5, 4)
    z, probs = perception.run(x)
    np.testing.assert_allclose(z, net.encode(x, agent=0))
    np.testing.assert_allclose(probs, net.predict_proba(x, agent=0))
    assert not np.allclose(z, net.encode(x, agent=1))
    assert np.allclose(perception.step(x[0])[0], z[0], atol=1e-6)
    np.testing.assert_allclose(perception.represent_controlled(x[0]), net.encode(x[:1], agent=1)[0], atol=1e-6)
    np.testing.assert_allclose(perception.decode(z[1], z[0]), net.decode_sequence(z[:2], agent=1)[-1])


# ------------------------------------------------------- (d) the human-robot set
def _run(tmp, *args):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "regen_bench", "data=buetepage_hr", "profile=smoke",
                           f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps", *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)


@pytest.mark.slow
def test_all_nine_cells_run_on_the_human_robot_set(tmp_path):
    require_shared("data", "buetepage_hr", "traj_data.npz")
    proc = _run(tmp_path, "+sweep=ablation")
    assert proc.returncode == 0, proc.stderr[-3000:]
    cells = {p.parent.name: p.parent for p in (tmp_path / "results").glob("*/*/status.json")}
    assert set(cells) == {f"{m}-{s}" for m in ("mtl_rwae", "rwae_cl", "cl") for s in ("seg", "segw", "noseg")}
    for name, d in cells.items():
        assert json.loads((d / "status.json").read_text())["status"] == "done", name
    # the robot's joint angles: RMSE in degrees (no centimetre figure), for the BIPs and the baselines
    import pandas as pd

    m = pd.read_csv(cells["cl-noseg"] / "metrics.csv")
    rmse = m[m["metric"].str.contains("rmse")].set_index(["classification", "metric"])["value"]
    for mode in ("optimal", "nn"):
        assert np.isfinite(rmse[(mode, "bip_rmse_deg")]) and rmse[(mode, "bip_rmse_deg")] > 0
        assert np.isnan(rmse[(mode, "bip_rmse_cm")])
        assert np.isfinite(rmse[(mode, "hold_rmse_deg")]) and np.isnan(rmse[(mode, "hold_rmse_cm")])
    # the latent configurations decode to the robot's 7 joint angles, also from a saved pipeline
    ex = np.load(cells["rwae_cl-noseg"] / "examples.npz")
    generated = [ex[k] for k in ex.files if k.startswith("generated")]
    assert generated and all(g.shape[-1] == 7 for g in generated)
    from regen_bench.pipeline import ReGenPipeline

    for model, seg in (("rwae_cl", "noseg"), ("mtl_rwae", "seg")):
        job = next((tmp_path / "sweeps").glob(f"*/multirun/model={model},segmentation={seg}"))
        pipe = ReGenPipeline.from_run(job)
        assert pipe.perception.encoder.agent_dofs == (9, 7)
        outs = [pipe.step(x) for x in ex["observed_0"][:12]]
        assert all(o.controlled.shape == (7,) and np.isfinite(o.controlled).all() for o in outs)


@pytest.mark.slow
def test_shared_layers_with_unequal_dofs_fail_naming_the_option(tmp_path):
    require_shared("data", "buetepage_hr", "traj_data.npz")
    proc = _run(tmp_path, "model=rwae_cl", "segmentation=noseg", "model.agent_layers=never")
    assert proc.returncode != 0
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if "model.agent_layers=never" in ln]
    assert lines and "9 observed and 7 controlled" in lines[0], (proc.stdout + proc.stderr)[-3000:]
