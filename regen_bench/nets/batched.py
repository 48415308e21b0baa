"""Stacked members: M networks of one kind advanced by the same operations.

RWAE and MTL RWAE members (:class:`~regen_bench.nets.rwae.RWAE`) have their
parameters stacked along a leading member dimension; every linear layer
becomes one ``baddbmm`` over members and the encoder recurrence runs all
members in the same per-step matmuls
(:class:`~regen_bench.nets.layers.EncoderRecurrence`). Batches are
time-major with a member axis: x ``(T, M, N, D)``, mask ``(T, M, N)``; each
member's own batch sits in ``[:T_j, j, :N_j]`` and the rest is padding
(masked out of every loss term). Classifier members
(:func:`compute_classifier_losses`) run the solo ops member by member.

Agent-specific members (``agent_dofs``, :mod:`~regen_bench.nets.agents`)
stack their per-agent layers ``enc_x.<a>`` / ``dec_out.<a>`` like any other
parameter; an ``(M, N)`` agent id per sequence picks each sequence's layers
and the DOFs its reconstruction error runs over.

Latent sizes: members with ``D_z < D_max`` are padded with exactly inert
units. Their weights in and out are zero (:func:`pad_params`), their
encoder and prior noise is zero, so the padded z and prior samples are 0;
the decoder, prior, head and recurrence read them through zero columns, so
they change no output and get zero gradients (Adam then leaves them at
zero), and they add 0 to every squared distance of the MMD. The IMQ
constants use each member's own D_z: ``C/(C + d) = c/(c + d/f)`` with
``C = f c``, so the MMD runs on samples scaled by ``1/sqrt(f)`` with the
raw constants (f = 2 D_z with ``mmd_scale_by_dim``, else 1).

Randomness: each member draws its dropout masks and noise from its own
``torch.Generator`` in the order, and with the shapes, that the solo model
draws them from torch's global stream, so member j of a batch computes what
the model trained alone computes (up to float rounding).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .agents import compute_agent_recon_per_frame, pad_dofs, select_by_agent
from .layers import SIGMA_FLOOR, make_dropout_mask, run_encoder_recurrence
from .losses import (combine_losses, compute_mmd_per_step, compute_recon_per_frame,
                     compute_weighted_cel_per_frame)

__all__ = ["pad_params", "unpad_params", "draw_noise", "compute_member_losses",
           "compute_classifier_losses"]

# parameter -> (axis, layout) of its latent axis: "z" = D_z, "two" = [mu | s],
# "dec" = the decoder input [z_t | z_{t-1} | CL(z_t)]
_LATENT_AXES = {"enc_z.weight": (1, "z"), "enc_out.weight": (0, "two"), "enc_out.bias": (0, "two"),
                "prior.0.weight": (1, "z"), "prior.3.weight": (0, "two"), "prior.3.bias": (0, "two"),
                "head.0.weight": (1, "z"), "decoder.0.weight": (1, "dec")}


def _latent_index(layout: str, d_z: int, d_max: int, n_classes: int) -> torch.Tensor:
    """Positions of a member's ``D_z``-sized axis inside the padded ``D_max`` axis."""
    z = torch.arange(d_z)
    if layout == "z":
        return z
    if layout == "two":
        return torch.cat([z, d_max + z])
    return torch.cat([z, d_max + z, 2 * d_max + torch.arange(n_classes)])


def pad_params(state: dict, d_z: int, d_max: int, n_classes: int = 0) -> dict:
    """A solo state dict -> the same tensors with latent axes zero-padded to ``d_max``.

    d_z = d_max (and every classifier state) returns clones of the tensors.
    """
    out = {}
    for name, w in state.items():
        spec = _LATENT_AXES.get(name)
        if spec is None or d_z == d_max:
            out[name] = w.detach().clone()
            continue
        axis, layout = spec
        idx = _latent_index(layout, d_z, d_max, n_classes).to(w.device)
        shape = list(w.shape)
        shape[axis] = {"z": d_max, "two": 2 * d_max, "dec": 2 * d_max + n_classes}[layout]
        padded = w.new_zeros(shape)
        out[name] = padded.index_copy_(axis, idx, w.detach())
    return out


def unpad_params(padded: dict, d_z: int, d_max: int, n_classes: int = 0) -> dict:
    """Inverse of :func:`pad_params`: the member's own ``D_z``-sized tensors (copies)."""
    out = {}
    for name, w in padded.items():
        spec = _LATENT_AXES.get(name)
        if spec is None or d_z == d_max:
            out[name] = w.detach().clone()
            continue
        axis, layout = spec
        out[name] = w.detach().index_select(axis, _latent_index(layout, d_z, d_max,
                                                                n_classes).to(w.device))
    return out


def _place(blocks, t_max: int, n_max: int, width: int, fill: float, like: torch.Tensor):
    """Per-member ``(T_j, N_j, w_j)`` blocks -> ``(T, M, N, width)``, ``fill`` elsewhere."""
    out = like.new_full((t_max, len(blocks), n_max, width), fill)
    for j, b in enumerate(blocks):
        if b is not None:
            out[:b.shape[0], j, :b.shape[1], :b.shape[2]] = b
    return out


def draw_noise(members, sizes, dims: dict, training: bool, gens, like: torch.Tensor) -> dict:
    """Dropout masks and Gaussian noise of one forward pass, per member from its generator.

    members: per member ``(dropout p, D_z)``; sizes: per member its batch
    ``(T_j, N_j)``; dims: ``hidden``, ``n_classes``, ``d_max``. The draw order
    is the solo RWAE's: [enc mask], eps, [prior mask], eps_p, [head mask],
    [decoder mask]. Training off: only eps_p (from the evaluation generators
    ``gens``). Returns name -> ``(T, M, N, width)`` or None.
    """
    t_max = max(s[0] for s in sizes)
    n_max = max(s[1] for s in sizes)
    h, dt, dev = dims["hidden"], like.dtype, like.device
    seq = [("enc", "mask"), ("eps", "z"), ("prior", "mask"), ("eps_p", "z")]
    if dims["n_classes"]:
        seq.append(("head", "mask"))
    seq.append(("dec", "mask"))
    got = {name: [] for name, _ in seq}
    for (p, d_z), (t, n), g in zip(members, sizes, gens):
        for name, what in seq:
            if what == "z" and (training or name == "eps_p"):
                got[name].append(torch.randn(t, n, d_z, dtype=dt, device=dev, generator=g))
            elif what == "mask" and training and p > 0:
                got[name].append(make_dropout_mask((t, n, h), p, dt, dev, g))
            else:
                got[name].append(None)
    out = {}
    for name, what in seq:
        if all(b is None for b in got[name]):
            out[name] = None
        else:
            out[name] = _place(got[name], t_max, n_max, dims["d_max"] if what == "z" else h,
                               0.0 if what == "z" else 1.0, like)
    return out


def _linear(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Per-member linear layer: x ``(T, M, N, I)``, w ``(M, O, I)``, b ``(M, O)`` -> ``(T, M, N, O)``."""
    t, m, n, i = x.shape
    xm = x.transpose(0, 1).reshape(m, t * n, i)
    return torch.baddbmm(b.unsqueeze(1), xm, w.transpose(1, 2)).view(m, t, n, -1).transpose(0, 1)


def _mlp(x, p: dict, prefix: str, mask):
    """``Linear -> ReLU -> Dropout -> Linear`` of the stacked ``prefix`` MLP."""
    h = F.relu(_linear(x, p[f"{prefix}.0.weight"], p[f"{prefix}.0.bias"]))
    if mask is not None:
        h = h * mask
    return _linear(h, p[f"{prefix}.3.weight"], p[f"{prefix}.3.bias"])


def _agent_linears(x, p: dict, prefix: str, agent_dofs, agents, inputs: bool):
    """Per-agent stacked layers ``prefix.<a>`` (agent models): each sequence gets its agent's.

    inputs: the encoder's x_t layers (agent a reads its own D_a columns of x),
    else the decoder's output layers (outputs zero-padded to D_max).
    """
    width = max(agent_dofs)
    outs = []
    for a, d in enumerate(agent_dofs):
        w, b = p[f"{prefix}.{a}.weight"], p[f"{prefix}.{a}.bias"]
        outs.append(_linear(x[..., :d], w, b) if inputs else pad_dofs(_linear(x, w, b), width))
    return select_by_agent(outs, agents)


def _rwae_forward(p: dict, x, noise: dict, d_max: int, agents=None, agent_dofs=None) -> dict:
    """Stacked :meth:`RWAE.forward_tm`: z, z_prior ``(T, M, N, D_max)``, x_hat, logits.

    agents ``(M, N)`` and agent_dofs: members with agent-specific layers."""
    if agent_dofs is None:
        pre = _linear(x, p["enc_x.weight"], p["enc_x.bias"])
    else:
        pre = _agent_linears(x, p, "enc_x", agent_dofs, agents, inputs=True)
    eps = noise["eps"]
    if eps is None:
        eps = pre.new_zeros(pre.shape[:3] + (d_max,))
    z = run_encoder_recurrence(pre, p["enc_z.weight"], p["enc_out.weight"], p["enc_out.bias"],
                               eps, noise["enc"])
    z_prev = torch.cat([torch.zeros_like(z[:1]), z[:-1]], dim=0)
    mu_p, s_p = _mlp(z_prev, p, "prior", noise["prior"]).split(d_max, dim=-1)
    z_prior = mu_p + (F.softplus(s_p) + SIGMA_FLOOR) * noise["eps_p"]
    parts = [z, z_prev]
    out = {"z": z, "z_prior": z_prior}
    if "head.0.weight" in p:
        out["logits"] = _mlp(z, p, "head", noise.get("head"))
        parts.append(torch.softmax(out["logits"], dim=-1))
    if agent_dofs is None:
        out["x_hat"] = _mlp(torch.cat(parts, dim=-1), p, "decoder", noise["dec"])
        return out
    h = F.relu(_linear(torch.cat(parts, dim=-1), p["decoder.0.weight"], p["decoder.0.bias"]))
    if noise["dec"] is not None:
        h = h * noise["dec"]
    out["x_hat"] = _agent_linears(h, p, "dec_out", agent_dofs, agents, inputs=False)
    return out


def compute_classifier_losses(leaves: list[dict], batches, dropouts, gens, training: bool,
                              weights) -> tuple[dict, torch.Tensor]:
    """Weighted CEL of each classifier member on its own batch: terms ``(M,)``, valid frames ``(M,)``.

    leaves: per member its parameters (the solo state-dict names); batches:
    per member ``(x (T_j, N_j, D), mask, y)``. No stacking: a CPU step of
    these LSTMs is arithmetic in torch's fused LSTM kernel (the op
    ``nn.LSTM`` calls), and padded stacked buffers only added memory
    traffic (measured 40 % slower per member at 15 members); each member
    runs the solo ops on its own tensors, in the solo order of draws
    ([input mask], [output mask]), so it is the solo computation exactly.
    """
    names = ("lstm.weight_ih_l0", "lstm.weight_hh_l0", "lstm.bias_ih_l0", "lstm.bias_hh_l0")
    cels, losses, nvs = [], [], []
    for p, (x, mask, y), drop, g in zip(leaves, batches, dropouts, gens):
        use_drop = training and drop > 0
        if use_drop:
            x = x * make_dropout_mask(x.shape, drop, x.dtype, x.device, g)
        h0 = x.new_zeros(1, x.shape[1], p["lstm.weight_hh_l0"].shape[1])
        h = torch._VF.lstm(x, (h0, h0), [p[k] for k in names], True, 1, 0.0, training, False,
                           False)[0]
        if use_drop:
            h = h * make_dropout_mask(h.shape, drop, h.dtype, h.device, g)
        logits = F.linear(h, p["out.weight"], p["out.bias"])
        terms = combine_losses(mask, cel=compute_weighted_cel_per_frame(logits, y, mask, weights))
        cels.append(terms["cel"])
        losses.append(terms["loss"])
        nvs.append(mask.sum())
    return {"loss": torch.stack(losses), "cel": torch.stack(cels)}, torch.stack(nvs)


def compute_member_losses(p: dict, x, mask, y, weights, noise: dict, d_max: int, lam,
                          mmd_factor, reduction: str | None = None, agents=None,
                          agent_dofs=None, cls_weight: float = 1.0) -> tuple[dict, torch.Tensor | None]:
    """Per-member eq. 3.2 terms of stacked RWAE / MTL RWAE members, each ``(M,)``.

    p: stacked parameters ``name -> (M, ...)``; x ``(T, M, N, D)``; mask
    ``(T, M, N)`` bool; y ``(T, M, N)`` int64 or None; weights ``(K,)`` or
    None; lam, mmd_factor ``(M,)``; reduction: the reconstruction error over
    DOFs (the members' RWAE ``recon`` option; None: the loss default);
    agents ``(M, N)`` and agent_dofs: agent-specific members (the
    reconstruction over each sequence's own agent's DOFs); cls_weight: the CEL's weight in the
    loss (``model.cls_weight``, one for the stack). Each
    term is the member's mean over its valid frames, as
    :func:`~regen_bench.nets.losses.combine_losses`.
    Returns (terms, logits ``(T, M, N, K)`` or None).
    """
    mf = mask.to(x.dtype)
    n_valid = mf.sum((0, 2)).clamp_min(1.0)
    zero = torch.zeros_like(mf)
    terms = {}
    total = torch.zeros_like(n_valid)
    out = _rwae_forward(p, x, noise, d_max, agents, agent_dofs)
    logits = out.get("logits")
    if agent_dofs is not None:
        recon = compute_agent_recon_per_frame(x, out["x_hat"], agents, agent_dofs, reduction or "sum")
    else:
        recon = (compute_recon_per_frame(x, out["x_hat"]) if reduction is None
                 else compute_recon_per_frame(x, out["x_hat"], reduction))
    terms["recon"] = torch.where(mask, recon, zero).sum((0, 2)) / n_valid
    t, m, n, _ = x.shape
    s = mmd_factor.rsqrt().view(1, m, 1, 1)
    mmd = compute_mmd_per_step((out["z"] * s).reshape(t * m, n, d_max),
                               (out["z_prior"] * s).reshape(t * m, n, d_max),
                               mask.reshape(t * m, n), scale_by_dim=False).view(t, m)
    terms["mmd"] = (mf.sum(2) * mmd).sum(0) / n_valid
    total = total + terms["recon"]
    total = total + lam * terms["mmd"]
    if logits is not None:
        cel = compute_weighted_cel_per_frame(logits, y, mask, weights)
        terms["cel"] = torch.where(mask, cel, zero).sum((0, 2)) / n_valid
        total = total + cls_weight * terms["cel"]
    terms["loss"] = total
    return terms, logits
