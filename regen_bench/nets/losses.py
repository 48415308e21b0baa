"""Loss terms of the (MTL) RWAE: thesis eq. 2.1 and eq. 3.2.

All functions are pure and work time-major, i.e. on batches laid out as
``(n_steps, n_seq, ...)`` with a float mask ``(n_steps, n_seq)`` that is 1 on
real frames and 0 on padding. Every term is computed only from unmasked
entries (``torch.where``, never ``0 * value``, so that a NaN/inf in a padded
step cannot leak into a loss or a gradient).

Normalisation (a documented deviation from the literal eq. 3.2, which sums
over time and averages over sequences): every term is averaged over the
valid frames of the batch, ``(1 / sum(mask)) * sum_{i,t} mask_it * [...]``.
This is eq. 3.2 divided by the batch's mean sequence length; it rescales all
terms alike, so lambda keeps its meaning, and losses are comparable across
data sets of different sequence lengths.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F

__all__ = [
    "IMQ_SCALES",
    "imq_kernel_mixture",
    "compute_mmd",
    "compute_mmd_per_step",
    "compute_recon_per_frame",
    "RECON_REDUCTIONS",
    "compute_weighted_cel_per_frame",
    "combine_losses",
]

#: Thesis 4.2.1: C in {0.1, 0.2, 0.5, 1, 2, 5, 10}. With ``scale_by_dim``
#: (``model.imq_scale=dim``) the kernels use C = 2 * D_z * c, the WAE reference
#: code's convention for a unit prior: E||x - y||^2 = 2 D_z for two unit
#: Gaussians, so the mixture stays in its sensitive range whatever D_z is.
#: The networks' default (``model.imq_scale=raw``) is the thesis's literal C.
IMQ_SCALES: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)


def imq_kernel_mixture(sq_dist: torch.Tensor, scales_c: torch.Tensor) -> torch.Tensor:
    """Mixture of IMQ kernels ``k = sum_C C / (C + d)`` on squared distances.

    sq_dist: ``(...,)`` squared Euclidean distances, any shape.
    scales_c: ``(n_scales,)`` the (already scaled) constants C.
    Returns ``(...,)``, same shape as ``sq_dist`` (plain autograd; the MMD
    uses the fused :class:`_WeightedImqSum` instead).
    """
    k = torch.zeros_like(sq_dist)
    for c in scales_c.tolist():
        k = k + (sq_dist + c).reciprocal() * c
    return k


class _MmdImq(torch.autograd.Function):
    """``out_t = sum_ij W_tij k(||x_ti - x_tj||^2)`` for the IMQ mixture k.

    x: ``(T, M, D_z)`` stacked samples; w: ``(T, M, M)`` symmetric pair
    weights (no gradient); scales: python floats. Analytic gradient
    ``d out_t / d x_ti = 4 (sum_j G_tij x_ti - sum_j G_tij x_tj)``,
    ``G = W * dk/dd``: one bmm, where autograd would chain
    distance, division and reduction backward passes. ``dk/dd = -sum_C C /
    (C + d)^2`` is accumulated in the same pass as k (the kernel is the most
    expensive part of a training step: T x (2N)^2 entries x 7 scales).
    """

    @staticmethod
    def forward(ctx, x, w, scales, compiled=False):
        need_grad = ctx.needs_input_grad[0]
        if compiled:
            out, g = _compiled_kernel()(x, w, tuple(scales), need_grad)
            if need_grad:
                ctx.save_for_backward(x, g)
            return out
        n, m = x.shape[0], x.shape[1]
        out = x.new_empty(n)
        dk_all = x.new_empty(n, m, m) if need_grad else None
        rows = max(1, KERNEL_CHUNK // (m * m))
        for i in range(0, n, rows):  # row chunks stay in cache across the 7 scales' passes
            j = min(n, i + rows)
            _imq_chunk(x[i:j], w[i:j] if w.shape[0] > 1 else w, scales, out[i:j],
                       None if dk_all is None else dk_all[i:j])
        if need_grad:
            ctx.save_for_backward(x, dk_all)
        return out

    @staticmethod
    def backward(ctx, grad_out):
        x, g_all = ctx.saved_tensors
        grad_x = torch.empty_like(x)
        rows = max(1, KERNEL_CHUNK // (x.shape[1] * x.shape[1]))
        for i in range(0, x.shape[0], rows):
            j = min(x.shape[0], i + rows)
            g = g_all[i:j] * grad_out[i:j].view(-1, 1, 1)
            torch.baddbmm(g.sum(2, keepdim=True) * x[i:j], g, x[i:j], alpha=-1.0,
                          out=grad_x[i:j]).mul_(4.0)
        return grad_x, None, None, None


#: Entries of the (rows, M, M) kernel blocks processed at once (about 256 kB of
#: float32 per buffer): the 7 scales' passes then run in cache instead of
#: streaming the whole (T, M, M) block through memory 30 times (measured
#: about 1.4x on the kernel; the same numbers, entry by entry).
KERNEL_CHUNK = 65536


def _imq_chunk(x, w, scales, out, dk_out) -> None:
    """Rows of :class:`_MmdImq`: ``out = sum W k(d)`` into out ``(r,)``, ``W dk/dd`` into dk_out."""
    sq = (x * x).sum(-1)
    d = torch.baddbmm(sq.unsqueeze(2) + sq.unsqueeze(1), x, x.transpose(1, 2), alpha=-2.0)
    d.clamp_min_(0.0)
    k = dk = None
    r = torch.empty_like(d)
    for c in scales:
        torch.add(d, c, out=r)
        r.reciprocal_()
        if k is None:  # first scale initialises the buffers (no zero fill)
            k = r * c
            if dk_out is not None:
                dk = torch.mul(r, r, out=dk_out).mul_(-c)
            continue
        k.add_(r, alpha=c)
        if dk is not None:
            dk.addcmul_(r, r, value=-c)
    if dk is not None:
        dk.mul_(w)
    torch.sum(k.mul_(w), (1, 2), out=out)


def _mmd_kernel(x, w, scales, need_grad):
    """Traceable twin of ``_MmdImq.forward``: (out ``(T,)``, W * dk/dd or None)."""
    sq = (x * x).sum(-1)
    d = (sq.unsqueeze(2) + sq.unsqueeze(1) - 2.0 * torch.bmm(x, x.transpose(1, 2))).clamp_min(0.0)
    k = torch.zeros_like(d)
    dk = torch.zeros_like(d)
    for c in scales:
        r = 1.0 / (d + c)
        k = k + c * r
        if need_grad:
            dk = dk - c * r * r
    return (k * w).sum((1, 2)), (dk * w if need_grad else None)


_COMPILED: list = []


def _compiled_kernel():
    """``torch.compile`` of :func:`_mmd_kernel` (one fused C++ loop; built on first use)."""
    if not _COMPILED:
        _COMPILED.append(torch.compile(_mmd_kernel, dynamic=True))
    return _COMPILED[0]


_BLOCK_CACHE: dict = {}


def _pairwise_sq_dist(a: torch.Tensor) -> torch.Tensor:
    """``(B, n, d) -> (B, n, n)`` squared distances, clamped at 0 (autograd path)."""
    sq = (a * a).sum(-1)
    d = sq.unsqueeze(-1) + sq.unsqueeze(-2) - 2.0 * torch.bmm(a, a.transpose(1, 2))
    return d.clamp_min(0.0)


def _block_masks(n_seq: int, unbiased: bool, dtype, device) -> torch.Tensor:
    """``(2, 4N^2)``: flat indicators of same-set pairs (QQ, PP; no diagonal
    when unbiased) and of cross pairs (QP, PQ) of the stacked [Q; P] samples."""
    key = (n_seq, unbiased, dtype, str(device))
    hit = _BLOCK_CACHE.get(key)
    if hit is None:
        idx = torch.arange(2 * n_seq, device=device) >= n_seq
        same = (idx.unsqueeze(0) == idx.unsqueeze(1)).to(dtype)
        cross = 1.0 - same
        if unbiased:
            eye = torch.eye(2 * n_seq, dtype=dtype, device=device)
            same = same - eye
            # the paired (q_i, p_i): p_i comes from Prior(z_{i,t-1}) of the same sequence
            cross = cross - eye.roll(n_seq, dims=1)
        hit = torch.stack([same.reshape(-1), cross.reshape(-1)])
        _BLOCK_CACHE[key] = hit
    return hit


def compute_mmd_per_step(q: torch.Tensor, p: torch.Tensor, mask: torch.Tensor | None = None,
                         scales: Sequence[float] = IMQ_SCALES, scale_by_dim: bool = True,
                         unbiased: bool = True, fused: bool = True,
                         compiled: bool = False) -> torch.Tensor:
    """MMD^2 between encodings and prior samples at every timestep (eq. 2.1).

    q: ``(n_steps, n_seq, D_z)`` encodings (samples of Q_{z_t}).
    p: ``(n_steps, n_seq, D_z)`` prior samples (samples of P_{z_t}).
    mask: ``(n_steps, n_seq)`` 1/True on valid frames; None = all valid.
    Returns ``(n_steps,)``: at step t the estimate over the n_t valid
    sequences; 0 where n_t < 2.

    ``unbiased`` (default): off-diagonal means for all three terms (the
    U-statistic over sequences). WAE's estimator takes the full mean for the
    QP term; here the pairs (q_i, p_i) are dependent - the prior sample p_i
    is drawn from Prior(z_{i,t-1}) of the same sequence - and including them
    biases the estimate negative (the prior tracking its own sequence would
    "lower" the MMD). ~0 in expectation for two independent samples of one
    distribution. ``unbiased=False``: the V-statistic (all pairs),
    exactly 0 for identical sample sets and never negative. ``fused=False``:
    the same numbers through plain autograd (reference and benchmark).
    ``compiled=True``: the fused path's kernel through ``torch.compile``
    (needs a C++ compiler; tens of seconds to build once per process and
    shape family, then about 3x faster than the eager kernel).
    """
    if q.shape != p.shape or q.dim() != 3:
        raise ValueError(f"q and p must both be (n_steps, n_seq, D_z); got {tuple(q.shape)} "
                         f"and {tuple(p.shape)}")
    n_steps, n_seq, d_z = q.shape
    factor = 2.0 * d_z if scale_by_dim else 1.0
    c = [factor * s for s in scales]
    with torch.no_grad():
        if mask is None:
            m = torch.ones(n_steps, n_seq, dtype=q.dtype, device=q.device)
        else:
            m = mask.to(q.dtype)
        n = m.sum(1)
        ok = n >= 2
        safe_n = torch.where(ok, n, torch.full_like(n, 2.0))
        a = 1.0 / (safe_n * (safe_n - 1.0)) if unbiased else 1.0 / (safe_n * safe_n)
        b = torch.where(ok, a, torch.zeros_like(n))
        a = torch.where(ok, a, torch.zeros_like(n))
        blocks = _block_masks(n_seq, unbiased, q.dtype, q.device)     # (2, 4N^2)
        full = mask is None or bool(m.all())
        if full:  # the common unpadded batch: one weight matrix for all steps
            a, b = a[:1], b[:1]
        # QP and PQ blocks each carry -1/n^2: together the "-2/n^2 sum k(q, p)"
        w = (a.unsqueeze(1) * blocks[0] - b.unsqueeze(1) * blocks[1]).view(-1, 2 * n_seq,
                                                                           2 * n_seq)
        if not full:
            m2 = torch.cat([m, m], dim=1)
            w.mul_(m2.unsqueeze(2)).mul_(m2.unsqueeze(1))
    x = torch.cat([q, p], dim=1)
    if not fused:
        k = imq_kernel_mixture(_pairwise_sq_dist(x), torch.tensor(c, dtype=x.dtype))
        return (k * w).sum((1, 2))
    return _MmdImq.apply(x, w, c, compiled)


def compute_mmd(q: torch.Tensor, p: torch.Tensor, scales: Sequence[float] = IMQ_SCALES,
                scale_by_dim: bool = True, unbiased: bool = True) -> torch.Tensor:
    """MMD^2 between two sample sets ``(n, D_z)`` each; a scalar tensor."""
    if q.dim() != 2:
        raise ValueError(f"q and p must be (n, D_z); got {tuple(q.shape)}")
    return compute_mmd_per_step(q.unsqueeze(0), p.unsqueeze(0), None, scales, scale_by_dim,
                                unbiased)[0]


RECON_REDUCTIONS = ("sum", "mean")


def compute_recon_per_frame(x: torch.Tensor, x_hat: torch.Tensor, reduction: str = "sum") -> torch.Tensor:
    """Squared reconstruction error per frame.

    x, x_hat: ``(n_steps, n_seq, D)``. Returns ``(n_steps, n_seq)``.
    ``reduction="sum"`` (default): the thesis's cost c(x, y) = ||x - y||^2 of
    eq. 2.1, summed over the D DOFs. ``"mean"`` (``model.recon=mean``): averaged
    over DOFs, which weighs reconstruction 1/D against lambda * MMD and the CEL.
    """
    if reduction not in RECON_REDUCTIONS:
        raise ValueError(f"reduction (model.recon) must be 'sum' or 'mean'; got {reduction!r}")
    diff = x_hat - x
    sq = diff * diff  # cheaper backward than pow(2)
    return sq.sum(-1) if reduction == "sum" else sq.mean(-1)


def compute_weighted_cel_per_frame(logits: torch.Tensor, targets: torch.Tensor,
                                   mask: torch.Tensor,
                                   class_weights: torch.Tensor | None = None) -> torch.Tensor:
    """Weighted cross-entropy ``-w_y log softmax(o)_y`` per frame (eq. 3.2).

    logits: ``(n_steps, n_seq, K)``; targets: ``(n_steps, n_seq)`` int64 (any
    value on padding); mask: ``(n_steps, n_seq)`` bool; class_weights:
    ``(K,)`` or None (= eq. 3.1, unit weights). Returns ``(n_steps, n_seq)``,
    0 on padding.
    """
    safe_t = torch.where(mask, targets, torch.zeros_like(targets))
    logp = F.log_softmax(logits, dim=-1)
    nll = -logp.gather(-1, safe_t.unsqueeze(-1)).squeeze(-1)
    if class_weights is not None:
        nll = nll * class_weights[safe_t]
    return torch.where(mask, nll, torch.zeros_like(nll))


def combine_losses(mask: torch.Tensor, recon: torch.Tensor | None = None,
                   mmd_per_step: torch.Tensor | None = None, lam: float = 1.0,
                   cel: torch.Tensor | None = None, cls_weight: float = 1.0) -> dict[str, torch.Tensor]:
    """Masked combination of the terms (eq. 3.2, normalised per valid frame).

    mask: ``(n_steps, n_seq)`` bool. recon, cel: ``(n_steps, n_seq)`` per
    frame; mmd_per_step: ``(n_steps,)``. Returns scalar tensors ``loss`` and
    each present term (``recon``, ``mmd``, ``cel``), each the mean over valid
    frames, ``loss = recon + lam * mmd + cls_weight * cel`` (``model.cls_weight``;
    1 is eq. 3.2; the ``cel`` term is reported unweighted).
    """
    mf = mask.to(torch.float32 if recon is None else recon.dtype)
    n_valid = mf.sum().clamp_min(1.0)
    out: dict[str, torch.Tensor] = {}
    total = torch.zeros((), dtype=mf.dtype, device=mf.device)
    if recon is not None:
        out["recon"] = torch.where(mask, recon, torch.zeros_like(recon)).sum() / n_valid
        total = total + out["recon"]
    if mmd_per_step is not None:
        # sum_{i,t} delta_it * MMD_t = sum_t n_t * MMD_t
        out["mmd"] = (mf.sum(1) * mmd_per_step).sum() / n_valid
        total = total + lam * out["mmd"]
    if cel is not None:
        out["cel"] = torch.where(mask, cel, torch.zeros_like(cel)).sum() / n_valid
        total = total + cls_weight * out["cel"]  # x * 1.0 is x exactly: eq. 3.2's bits at the default
    out["loss"] = total
    return out
