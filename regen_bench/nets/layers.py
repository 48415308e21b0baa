"""Building blocks shared by the solo networks and the batched trainer.

Dropout masks (:func:`make_dropout_mask`, optionally from an explicit
``torch.Generator`` so a batch of members reproduces each member's own
random stream) and the encoder recurrence of the RWAE as a hand-written
forward/backward (:class:`EncoderRecurrence`) over a member dimension:
one model is the case ``M = 1`` (:func:`run_encoder_recurrence` accepts
both layouts), a batch of stacked models runs every member in the same
per-step matmuls.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

__all__ = ["SIGMA_FLOOR", "make_dropout_mask", "FastDropout", "EncoderRecurrence",
           "run_encoder_recurrence", "run_encoder_reference"]

SIGMA_FLOOR = 1e-4
#: Use :func:`make_dropout_mask`'s integer-slicing RNG on the CPU (False:
#: ``bernoulli_``; kept switchable for the benchmark's ablation).
FAST_CPU_DROPOUT = True


def make_dropout_mask(shape, p: float, dtype: torch.dtype, device,
                      generator: torch.Generator | None = None) -> torch.Tensor:
    """Inverted-dropout mask ``(*shape)``: 0 with probability ~p, else 1 / keep.

    On the CPU the mask comes from 16-bit slices of 64-bit random integers
    (4 draws per generator call): about 4x cheaper than ``bernoulli_``, which
    dominated the step's RNG cost. p is quantised to 1/65536 and the scale
    uses the quantised keep probability, so the mask's mean is exactly 1.
    ``generator``: draw from it instead of torch's global stream.
    """
    keep = 1.0 - p
    dev = torch.device(device)
    if dev.type != "cpu" or not FAST_CPU_DROPOUT:
        return torch.empty(shape, dtype=dtype, device=dev).bernoulli_(keep,
                                                                      generator=generator).div_(keep)
    n = 1
    for s in shape:
        n *= int(s)
    thr = int(round(keep * 65536))
    bits = torch.empty((n + 3) // 4, dtype=torch.int64).random_(-2 ** 63, 2 ** 63 - 1,
                                                                generator=generator)
    u16 = bits.view(torch.int16)[:n].view(shape)
    return (u16 < thr - 32768).to(dtype).mul_(65536.0 / thr)


class FastDropout(nn.Module):
    """Drop-in ``nn.Dropout`` using :func:`make_dropout_mask` (same semantics)."""

    def __init__(self, p: float):
        super().__init__()
        self.p = float(p)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        return x * make_dropout_mask(x.shape, self.p, x.dtype, x.device)

    def extra_repr(self) -> str:
        return f"p={self.p}"


class EncoderRecurrence(torch.autograd.Function):
    """z_t = mu_t + softplus(s_t) * eps_t, [mu_t, s_t] = W2 (m_t * tanh(pre_t + Wz z_{t-1})) + b2.

    Member-batched, time-major: pre ``(T, M, N, H)`` (= W_x x_t + b1, for
    all t), wz ``(M, H, D_z)``, w2 ``(M, 2 D_z, H)``, b2 ``(M, 2 D_z)``, eps
    ``(T, M, N, D_z)``, dmask ``(T, M, N, H)`` (inverted-dropout mask) or an
    empty tensor for none. Output z ``(T, M, N, D_z)``.

    The backward pass is BPTT by hand: per step only the two small batched
    matmuls that carry the gradient to z_{t-1}; the weight gradients are
    single contractions over all steps after the loop.
    """

    @staticmethod
    def forward(ctx, pre, wz, w2, b2, eps, dmask):
        n_steps, n_mem, n_seq, hidden = pre.shape
        d_z = wz.shape[2]
        has_drop = dmask.numel() > 0
        wz_t = wz.transpose(1, 2)
        w_mu_t, w_s_t = w2[:, :d_z].transpose(1, 2), w2[:, d_z:].transpose(1, 2)
        b_mu, b_s = b2[:, None, :d_z], b2[:, None, d_z:]
        th = pre.new_empty(n_steps, n_mem, n_seq, hidden)   # tanh hidden
        hm = pre.new_empty(th.shape) if has_drop else th    # after dropout
        mu = pre.new_empty(n_steps, n_mem, n_seq, d_z)
        s = pre.new_empty(mu.shape)                         # separate buffers: contiguous softplus
        z = pre.new_empty(mu.shape)
        z_prev = pre.new_zeros(n_mem, n_seq, d_z)
        for t in range(n_steps):
            h_t = th[t]
            torch.baddbmm(pre[t], z_prev, wz_t, out=h_t)
            h_t.tanh_()
            if has_drop:
                h_t = torch.mul(h_t, dmask[t], out=hm[t])
            torch.baddbmm(b_mu, h_t, w_mu_t, out=mu[t])
            torch.baddbmm(b_s, h_t, w_s_t, out=s[t])
            sigma = F.softplus(s[t]).add_(SIGMA_FLOOR)
            torch.addcmul(mu[t], sigma, eps[t], out=z[t])
            z_prev = z[t]
        # d z / d s = eps * sigmoid(s); stored as [1, eps*sigmoid(s)] so the
        # backward step builds d o_t with a single broadcast multiply.
        dz_do = torch.ones(n_steps, n_mem, n_seq, 2, d_z, dtype=pre.dtype, device=pre.device)
        torch.mul(eps, torch.sigmoid(s), out=dz_do[:, :, :, 1])
        gate = 1.0 - th * th   # d tanh
        if has_drop:
            gate.mul_(dmask)
        ctx.save_for_backward(wz, w2, z, hm, gate, dz_do)
        return z

    @staticmethod
    def backward(ctx, grad_z):
        wz, w2, z, hm, gate, dz_do = ctx.saved_tensors
        n_steps, n_mem, n_seq, d_z = z.shape
        hidden = hm.shape[3]
        grad_z = grad_z.contiguous()
        g_o = grad_z.new_empty(n_steps, n_mem, n_seq, 2, d_z)
        g_pre = grad_z.new_empty(n_steps, n_mem, n_seq, hidden)
        g_next = None
        for t in range(n_steps - 1, -1, -1):
            gz = grad_z[t] if g_next is None else grad_z[t] + g_next
            g_o_t = g_o[t]
            torch.mul(gz.unsqueeze(2), dz_do[t], out=g_o_t)
            g_h = torch.bmm(g_o_t.view(n_mem, n_seq, 2 * d_z), w2)
            torch.mul(g_h, gate[t], out=g_pre[t])
            if t > 0:
                g_next = torch.bmm(g_pre[t], wz)
        # member-major copies: one bmm per weight over all steps and sequences
        g_o2 = g_o.view(n_steps, n_mem, n_seq, 2 * d_z).transpose(0, 1).reshape(n_mem, -1, 2 * d_z)
        g_w2 = g_o2.transpose(1, 2).bmm(hm.transpose(0, 1).reshape(n_mem, -1, hidden))
        g_b2 = g_o2.sum(1)
        g_wz = None
        if ctx.needs_input_grad[1] and n_steps > 1:
            gp = g_pre[1:].transpose(0, 1).reshape(n_mem, -1, hidden)
            g_wz = gp.transpose(1, 2).bmm(z[:-1].transpose(0, 1).reshape(n_mem, -1, d_z))
        elif ctx.needs_input_grad[1]:
            g_wz = torch.zeros_like(wz)
        return g_pre, g_wz, g_w2, g_b2, None, None


def run_encoder_recurrence(pre, wz, w2, b2, eps, dmask):
    """:class:`EncoderRecurrence` for one model or a stack of members.

    One model: pre ``(T, N, H)``, wz ``(H, D_z)``, w2 ``(2 D_z, H)``, b2
    ``(2 D_z,)``, eps ``(T, N, D_z)``, dmask ``(T, N, H)`` or None; returns
    z ``(T, N, D_z)``. Members: the class's layout (leading member
    dimension on the weights), returns ``(T, M, N, D_z)``.
    """
    if wz.dim() == 3:
        return EncoderRecurrence.apply(pre, wz, w2, b2, eps,
                                       pre.new_empty(0) if dmask is None else dmask)
    dm = pre.new_empty(0) if dmask is None else dmask.unsqueeze(1)
    z = EncoderRecurrence.apply(pre.unsqueeze(1), wz.unsqueeze(0), w2.unsqueeze(0),
                                b2.unsqueeze(0), eps.unsqueeze(1), dm)
    return z.squeeze(1)


def run_encoder_reference(pre: torch.Tensor, wz: torch.Tensor, w2: torch.Tensor,
                          b2: torch.Tensor, eps: torch.Tensor,
                          dmask: torch.Tensor | None) -> torch.Tensor:
    """Plain-autograd version of the one-model recurrence (same signature).

    pre ``(T, N, H)``; returns z ``(T, N, D_z)``. Used by tests and as a
    fallback when a second derivative is needed.
    """
    d_z = wz.shape[1]
    z_prev = pre.new_zeros(pre.shape[1], d_z)
    out = []
    for t in range(pre.shape[0]):
        h = torch.tanh(pre[t] + z_prev @ wz.t())
        if dmask is not None:
            h = h * dmask[t]
        o = h @ w2.t() + b2
        z_prev = o[:, :d_z] + (F.softplus(o[:, d_z:]) + SIGMA_FLOOR) * eps[t]
        out.append(z_prev)
    return torch.stack(out)
