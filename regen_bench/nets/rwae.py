"""Simplified (MTL) Recurrent Wasserstein Auto-Encoder (thesis 2.1.3, 3.2.2).

The latent ``z_t`` is the recurrent state (no separate hidden state):

    Enc([z_{t-1}, x_t]) -> (mu_t, sigma_t),   z_t = mu_t + sigma_t * eps_t
    Prior(z_{t-1})      -> (mu_p, sigma_p),   zp_t = mu_p + sigma_p * eps'_t
    CL(z_t)             -> softmax over K classes            (MTL only)
    Dec([z_t, z_{t-1}, CL(z_t)])  -> x_hat_t                 (CL part: MTL only)

with ``z_{-1} = 0``. Enc is ``Linear -> tanh -> Dropout -> Linear`` (to mu
and the pre-softplus sigma): z_{t-1} feeds back through it, and as in any
RNN cell a saturating hidden layer keeps the recurrence bounded (|mu_t| <=
||W2|| + |b2| whatever z_{t-1} is); with ReLU there, z grew to 1e12 and runs
diverged within 25 epochs at the thesis' learning rates (alpha ~ 0.05).
Prior, CL and Dec are ``Linear -> ReLU -> Dropout -> Linear``. Every MLP has
width ``hidden`` (Appendix B: shallow); one dropout probability for the
whole model; ``sigma = softplus(.) + 1e-4``. The MMD of eq. 2.1 compares, at
each step, the batch's encodings z_t with its prior samples zp_t; gradients
flow into both (the moving prior is learned jointly). Everything is causal:
step t uses frames <= t only, so :meth:`RWAE.step` (online) and
:meth:`RWAE.encode` (whole sequence) give the same numbers.

Speed: the sampled ``z_{t-1}`` feeding the encoder forces a loop over time.
Only that loop is sequential; it is a hand-written forward/backward
(:class:`~regen_bench.nets.layers.EncoderRecurrence`) over preallocated buffers with no autograd
bookkeeping per step, the ``x_t`` half of the first encoder layer is one
matmul for all steps before the loop, and the prior, head, decoder and
losses run vectorised over time after it. :func:`run_encoder_reference` is
the plain-autograd version of the same recurrence (tests check both agree).

Agents: with ``agent_dofs = (D_0, D_1)`` the x_t half of Enc's first layer
(``enc_x.<a>``) and Dec's last layer (``dec_out.<a>``) exist once per agent
(:mod:`~regen_bench.nets.agents`); batches then carry an agent id per
sequence and frames padded to ``D_max``. Without it (default) the model is
the thesis's, with the same parameters, names and numbers as before.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .agents import check_agent_ids, compute_agent_recon_per_frame, pad_dofs, select_by_agent
from .layers import (SIGMA_FLOOR, FastDropout, make_dropout_mask, run_encoder_recurrence,
                     run_encoder_reference)
from .losses import (combine_losses, compute_mmd_per_step,
                     compute_recon_per_frame, compute_weighted_cel_per_frame)

__all__ = ["RWAE", "run_encoder_reference", "make_dropout_mask", "FastDropout", "SIGMA_FLOOR",
           "to_time_major"]


def _mlp(n_in: int, hidden: int, n_out: int, dropout: float) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), FastDropout(dropout),
                         nn.Linear(hidden, n_out))


def to_time_major(a, width: int, name: str, device) -> tuple[torch.Tensor, bool]:
    """``(n_steps, width)`` or ``(n_seq, n_steps, width)`` numpy -> time-major float32
    tensor ``(n_steps, n_seq, width)`` on ``device``, and whether the input was a single sequence."""
    arr = np.asarray(a, dtype=np.float32)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] != width:
        raise ValueError(f"{name} must be (n_steps, {width}) or (n_seq, n_steps, {width}); "
                         f"got {np.shape(a)}")
    return torch.from_numpy(arr).to(device).transpose(0, 1), single


class RWAE(nn.Module):
    """Simplified RWAE, with an optional per-timestep classification head (MTL).

    n_dofs: D, the per-agent DOFs of a frame (one encoder serves both agents).
    latent_dim: D_z. hidden: width of every MLP. n_classes: K (0 = plain
    RWAE, no head). dropout: one probability for all dropout layers.
    lam: lambda of eq. 2.1. mmd_scale_by_dim: IMQ constants C = 2 D_z c
    (WAE convention) instead of the raw c in {0.1, ..., 10}. recon: ``"sum"``
    (thesis eq. 2.1, squared error summed over DOFs) or ``"mean"`` over DOFs.
    cls_weight: the weight of the MTL head's CEL in the loss (``model.cls_weight``; 1 = eq. 3.2).

    agent_dofs: None (one encoder input and decoder output layer for both
    agents) or per-agent DOFs ``(D_0, D_1)`` with ``n_dofs = max(agent_dofs)``:
    agent-specific input/output layers (agent 0 observed, 1 controlled).

    Batches are ``(n_seq, n_steps, D)``; the model works time-major inside.
    """

    def __init__(self, n_dofs: int, latent_dim: int = 16, hidden: int = 64, n_classes: int = 0,
                 dropout: float = 0.1, lam: float = 1.0, mmd_scale_by_dim: bool = True,
                 recon: str = "sum", agent_dofs=None, cls_weight: float = 1.0):
        super().__init__()
        agent_dofs = _check_agent_dofs(agent_dofs, n_dofs)
        if n_dofs < 1 or latent_dim < 1 or hidden < 1 or n_classes < 0:
            raise ValueError(f"RWAE sizes must be positive: n_dofs={n_dofs}, latent_dim="
                             f"{latent_dim}, hidden={hidden}, n_classes={n_classes}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1); got {dropout}")
        self.config = dict(n_dofs=int(n_dofs), latent_dim=int(latent_dim), hidden=int(hidden),
                           n_classes=int(n_classes), dropout=float(dropout), lam=float(lam),
                           mmd_scale_by_dim=bool(mmd_scale_by_dim), recon=str(recon))
        if agent_dofs is not None:  # absent for the shared model: its sidecar stays as it was
            self.config["agent_dofs"] = list(agent_dofs)
        if not (float(cls_weight) > 0.0 and math.isfinite(float(cls_weight))):
            raise ValueError(f"cls_weight (model.cls_weight) must be a positive number; got {cls_weight!r}")
        if float(cls_weight) != 1.0:  # absent at eq. 3.2's weight: the sidecar stays as it was
            self.config["cls_weight"] = float(cls_weight)
        self.cls_weight = float(cls_weight)
        self.agent_dofs = agent_dofs
        self.n_dofs, self.latent_dim, self.hidden = n_dofs, latent_dim, hidden
        self.n_classes, self.p_drop, self.lam = n_classes, float(dropout), float(lam)
        self.mmd_scale_by_dim = mmd_scale_by_dim
        self.recon = str(recon)
        # Enc: Linear(D + D_z -> H) split into its x part (bias here) and z part.
        self.enc_x = (nn.Linear(n_dofs, hidden) if agent_dofs is None
                      else nn.ModuleList(nn.Linear(d, hidden) for d in agent_dofs))
        self.enc_z = nn.Linear(latent_dim, hidden, bias=False)
        self.enc_out = nn.Linear(hidden, 2 * latent_dim)
        self.prior = _mlp(latent_dim, hidden, 2 * latent_dim, dropout)
        self.head = _mlp(latent_dim, hidden, n_classes, dropout) if n_classes else None
        if agent_dofs is None:
            self.decoder = _mlp(2 * latent_dim + n_classes, hidden, n_dofs, dropout)
        else:  # Dec's hidden layer shared, its last layer per agent
            self.decoder = nn.Sequential(nn.Linear(2 * latent_dim + n_classes, hidden), nn.ReLU(),
                                         FastDropout(dropout))
            self.dec_out = nn.ModuleList(nn.Linear(hidden, d) for d in agent_dofs)
        self.use_fused = True  # hand-written BPTT of the recurrence (False: plain autograd)
        self.fused_mmd = True  # analytic MMD-kernel gradient (False: plain autograd)
        self.compile_kernels = False  # torch.compile the MMD kernel (see compute_mmd_per_step)

    # ------------------------------------------------------------------ core
    def _input_tm(self, x_tm: torch.Tensor, agents: torch.Tensor | None) -> torch.Tensor:
        """The x_t half of Enc's first layer, all steps at once: ``(T, N, D) -> (T, N, H)``."""
        if self.agent_dofs is None:
            return self.enc_x(x_tm)
        check_agent_ids(agents, len(self.agent_dofs), x_tm.shape[1])
        # each agent's layer reads its own D_a columns only: padded DOFs have no influence
        return select_by_agent([lin(x_tm[..., :d]) for lin, d in zip(self.enc_x, self.agent_dofs)],
                               agents)

    def _encode_tm(self, x_tm: torch.Tensor, sample: bool,
                   agents: torch.Tensor | None = None) -> torch.Tensor:
        """x_tm ``(T, N, D)`` -> z ``(T, N, D_z)`` (samples if ``sample``, else mu).

        agents: ``(N,)`` agent ids (agent-specific models only)."""
        pre = self._input_tm(x_tm, agents)
        n_steps, n_seq, _ = pre.shape
        drop = self.training and self.p_drop > 0
        dmask = None
        if drop:
            dmask = make_dropout_mask(pre.shape, self.p_drop, pre.dtype, pre.device)
        if sample:
            eps = torch.randn(n_steps, n_seq, self.latent_dim, dtype=pre.dtype, device=pre.device)
        else:
            eps = pre.new_zeros(n_steps, n_seq, self.latent_dim)
        if self.use_fused:
            return run_encoder_recurrence(pre, self.enc_z.weight, self.enc_out.weight,
                                          self.enc_out.bias, eps, dmask)
        return run_encoder_reference(pre, self.enc_z.weight, self.enc_out.weight,
                                     self.enc_out.bias, eps, dmask)

    @staticmethod
    def _shift(z: torch.Tensor) -> torch.Tensor:
        """z_{t-1} for every t, with z_{-1} = 0: ``(T, N, D_z)``."""
        return torch.cat([torch.zeros_like(z[:1]), z[:-1]], dim=0)

    def _decode_tm(self, z: torch.Tensor, z_prev: torch.Tensor, agents: torch.Tensor | None = None):
        """Head and decoder, vectorised over time. Returns (x_hat ``(T, N, D)``, logits or None);
        agent-specific models: x_hat padded with zeros beyond each agent's D_a."""
        logits = None
        parts = [z, z_prev]
        if self.head is not None:
            logits = self.head(z)
            parts.append(torch.softmax(logits, dim=-1))
        h = self.decoder(torch.cat(parts, dim=-1))
        if self.agent_dofs is None:
            return h, logits
        check_agent_ids(agents, len(self.agent_dofs), z.shape[1])
        return select_by_agent([pad_dofs(lin(h), self.n_dofs) for lin in self.dec_out], agents), logits

    def _prior_tm(self, z_prev: torch.Tensor, sample: bool = True) -> torch.Tensor:
        o = self.prior(z_prev)
        mu, s = o.split(self.latent_dim, dim=-1)
        if not sample:
            return mu
        return mu + (F.softplus(s) + SIGMA_FLOOR) * torch.randn_like(mu)

    def forward_tm(self, x_tm: torch.Tensor, sample: bool | None = None,
                   prior_eps_generator: torch.Generator | None = None,
                   agents: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Full pass on a time-major batch ``x_tm (T, N, D)`` (agents ``(N,)``: agent models).

        Returns ``z, z_prior (T, N, D_z)``, ``x_hat (T, N, D)`` and
        ``logits (T, N, K)`` (MTL). ``sample`` defaults to ``self.training``;
        prior samples are always drawn (they are what the MMD compares with),
        from ``prior_eps_generator`` when given (deterministic evaluation).
        """
        if sample is None:
            sample = self.training
        z = self._encode_tm(x_tm, sample, agents)
        z_prev = self._shift(z)
        o = self.prior(z_prev)
        mu_p, s_p = o.split(self.latent_dim, dim=-1)
        eps_p = torch.randn(mu_p.shape, dtype=mu_p.dtype, device=mu_p.device,
                            generator=prior_eps_generator)
        z_prior = mu_p + (F.softplus(s_p) + SIGMA_FLOOR) * eps_p
        x_hat, logits = self._decode_tm(z, z_prev, agents)
        out = {"z": z, "z_prior": z_prior, "x_hat": x_hat}
        if logits is not None:
            out["logits"] = logits
        return out

    def compute_loss_tm(self, x_tm: torch.Tensor, mask_tm: torch.Tensor,
                        targets_tm: torch.Tensor | None = None,
                        class_weights: torch.Tensor | None = None,
                        sample: bool | None = None,
                        prior_eps_generator: torch.Generator | None = None,
                        agents: torch.Tensor | None = None):
        """Masked eq. 3.2 (eq. 2.1 without a head) on a time-major batch.

        x_tm ``(T, N, D)``, mask_tm ``(T, N)`` bool, targets_tm ``(T, N)``
        int64 (MTL), agents ``(N,)`` (agent models: the reconstruction runs
        over each sequence's own agent's DOFs). Returns (terms dict of
        scalar tensors, forward outputs).
        """
        out = self.forward_tm(x_tm, sample, prior_eps_generator, agents)
        if self.agent_dofs is None:
            recon = compute_recon_per_frame(x_tm, out["x_hat"], self.recon)
        else:
            recon = compute_agent_recon_per_frame(x_tm, out["x_hat"], agents, self.agent_dofs, self.recon)
        mmd = compute_mmd_per_step(out["z"], out["z_prior"], mask_tm,
                                   scale_by_dim=self.mmd_scale_by_dim, fused=self.fused_mmd,
                                   compiled=self.compile_kernels and self.fused_mmd)
        cel = None
        if self.head is not None:
            if targets_tm is None:
                raise ValueError("an MTL RWAE (n_classes > 0) needs per-frame targets")
            cel = compute_weighted_cel_per_frame(out["logits"], targets_tm, mask_tm, class_weights)
        return combine_losses(mask_tm, recon, mmd, self.lam, cel, self.cls_weight), out

    # ------------------------------------------------------------ numpy API
    def agent_width(self, agent: int | None) -> int:
        """DOFs of ``agent``'s frames: D (shared layers: any agent), else ``agent_dofs[agent]``."""
        if self.agent_dofs is None:
            return self.n_dofs
        if agent is None or not 0 <= int(agent) < len(self.agent_dofs):
            raise ValueError(f"this RWAE has agent-specific layers (agent_dofs={list(self.agent_dofs)}): "
                             f"pass agent=0 (observed) or agent=1 (controlled); got agent={agent!r}")
        return self.agent_dofs[int(agent)]

    def _agent_ids(self, agent: int | None, n_seq: int, device) -> torch.Tensor | None:
        if self.agent_dofs is None:
            return None
        return torch.full((n_seq,), int(agent), dtype=torch.int64, device=device)

    def _as_batch(self, x, agent: int | None = None):
        """x of ``agent`` -> (time-major ``(T, N, D)`` padded to D_max, single, agent ids or None)."""
        dev = next(self.parameters()).device
        x_tm, single = to_time_major(x, self.agent_width(agent), "x", dev)
        return pad_dofs(x_tm, self.n_dofs), single, self._agent_ids(agent, x_tm.shape[1], dev)

    def encode(self, x, agent: int | None = None) -> np.ndarray:
        """Deterministic encoding (mu path, no dropout).

        x: ``(n_steps, D_a)`` or ``(n_seq, n_steps, D_a)`` frames of ``agent``
        (0 observed, 1 controlled; needed with agent-specific layers, ignored
        without: then D_a = D). Returns z with the same leading shape and last
        dim D_z, float64.
        """
        x_tm, single, agents = self._as_batch(x, agent)
        with torch.inference_mode(), _eval_mode(self):
            z = self._encode_tm(x_tm, False, agents).transpose(0, 1)
        z = z.double().cpu().numpy()
        return z[0] if single else z

    def predict_proba(self, x, agent: int | None = None) -> np.ndarray:
        """Per-frame class probabilities (MTL) of ``agent``'s frames: ``(..., n_steps, K)`` float64."""
        if self.head is None:
            raise ValueError("predict_proba needs an MTL RWAE (n_classes > 0)")
        x_tm, single, agents = self._as_batch(x, agent)
        with torch.inference_mode(), _eval_mode(self):
            z = self._encode_tm(x_tm, False, agents)
            p = torch.softmax(self.head(z), dim=-1).transpose(0, 1)
        p = p.double().cpu().numpy()
        return p[0] if single else p

    def reconstruct(self, x, agent: int | None = None) -> np.ndarray:
        """Deterministic reconstruction ``x_hat`` of ``agent``'s x, same shape as x, float64."""
        x_tm, single, agents = self._as_batch(x, agent)
        with torch.inference_mode(), _eval_mode(self):
            z = self._encode_tm(x_tm, False, agents)
            x_hat, _ = self._decode_tm(z, self._shift(z), agents)
        x_hat = x_hat[..., :self.agent_width(agent)].transpose(0, 1).double().cpu().numpy()
        return x_hat[0] if single else x_hat

    def decode_sequence(self, z, agent: int | None = None) -> np.ndarray:
        """Decode latent trajectories from ``[z_t, z_{t-1}]`` pairs (z_{-1} = 0).

        z: ``(n_steps, D_z)`` or ``(n_seq, n_steps, D_z)``. For MTL the
        decoder gets the head's own probabilities ``CL(z_t)``. Returns
        ``(..., n_steps, D_a)`` float64: ``agent``'s DOFs (agent-specific
        layers; shared layers: D).
        """
        width = self.agent_width(agent)
        dev = next(self.parameters()).device
        z_tm, single = to_time_major(z, self.latent_dim, "z", dev)
        with torch.inference_mode(), _eval_mode(self):
            x_hat, _ = self._decode_tm(z_tm, self._shift(z_tm), self._agent_ids(agent, z_tm.shape[1], dev))
        x_hat = x_hat[..., :width].transpose(0, 1).double().cpu().numpy()
        return x_hat[0] if single else x_hat

    # ---------------------------------------------------------- online API
    def initial_state(self) -> torch.Tensor:
        """State before the first frame: z_{-1} = 0, ``(D_z,)`` (CPU/device tensor)."""
        dev = next(self.parameters()).device
        return torch.zeros(self.latent_dim, device=dev)

    def step(self, x_t, state: torch.Tensor, agent: int | None = None):
        """One online step (deterministic: mu path, eval-mode numerics).

        x_t: ``(D_a,)`` frame of ``agent`` (see :meth:`encode`); state:
        z_{t-1} ``(D_z,)`` from :meth:`initial_state` or the previous call
        (never modified). Returns ``(z_t (D_z,) float64, probs (K,) float64
        or None, new_state)``. Equal to the t-th row of :meth:`encode` /
        :meth:`predict_proba`.
        """
        width = self.agent_width(agent)
        x = torch.as_tensor(np.asarray(x_t, dtype=np.float32), device=state.device)
        if x.shape != (width,):
            raise ValueError(f"x_t must be ({width},); got {tuple(x.shape)}")
        enc_x = self.enc_x if self.agent_dofs is None else self.enc_x[int(agent)]
        with torch.inference_mode():
            # Same ops as the loop body of EncoderRecurrence (eval: no dropout, eps = 0).
            h = torch.addmm(enc_x(x.unsqueeze(0)), state.unsqueeze(0), self.enc_z.weight.t())
            h = torch.tanh(h)
            o = torch.addmm(self.enc_out.bias, h, self.enc_out.weight.t())
            z = o[0, :self.latent_dim].clone()
            probs = None
            if self.head is not None:
                was = self.head.training
                self.head.eval()
                probs = torch.softmax(self.head(z), dim=-1).double().cpu().numpy()
                self.head.train(was)
        return z.double().cpu().numpy(), probs, z


def _check_agent_dofs(agent_dofs, n_dofs: int) -> tuple[int, ...] | None:
    """None, or per-agent DOFs (each >= 1, at least two agents) whose maximum is ``n_dofs``."""
    if agent_dofs is None:
        return None
    dofs = tuple(int(d) for d in agent_dofs)
    if len(dofs) < 2 or min(dofs) < 1 or max(dofs) != n_dofs:
        raise ValueError(f"agent_dofs must list >= 2 positive DOF counts with maximum n_dofs={n_dofs}; "
                         f"got {list(agent_dofs)}")
    return dofs


class _eval_mode:
    """Context manager: module in eval mode, previous mode restored after.

    A module whose submodules are all in eval mode already is left alone (the same end state):
    ``Module.train`` sets the flag of every submodule through ``Module.__setattr__``, and the
    streaming pipeline enters this once per step (about a quarter of a latent decode step's time)."""

    def __init__(self, module: nn.Module):
        self.module = module

    def __enter__(self):
        self.was = self.module.training
        self.switch = self.was or any(m.training for m in self.module.modules())
        if self.switch:
            self.module.eval()

    def __exit__(self, *exc):
        if self.switch:
            self.module.train(self.was)
        return False
