"""Loss terms: MMD (IMQ mixture), weighted CEL, masking."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from regen_bench.nets.losses import (IMQ_SCALES, combine_losses, compute_mmd,
                                     compute_mmd_per_step, compute_weighted_cel_per_frame,
                                     imq_kernel_mixture)

torch.set_num_threads(1)


def _reference_mmd(q, p, mask, unbiased=True, scale_by_dim=True):
    """Brute force, one step at a time, plain autograd."""
    d_z = q.shape[-1]
    c = torch.tensor([(2 * d_z if scale_by_dim else 1) * s for s in IMQ_SCALES], dtype=q.dtype)
    out = []
    for t in range(q.shape[0]):
        qq, pp = q[t][mask[t]], p[t][mask[t]]
        n = len(qq)
        if n < 2:
            out.append(q.new_zeros(()))
            continue

        def k(a, b):
            return imq_kernel_mixture(((a[:, None] - b[None]) ** 2).sum(-1), c)

        if unbiased:
            off = 1 - torch.eye(n, dtype=q.dtype)
            # the paired (q_i, p_i) are dependent in the RWAE: off-diagonal cross term too
            out.append(((k(qq, qq) + k(pp, pp) - 2 * k(qq, pp)) * off).sum() / (n * (n - 1)))
        else:
            out.append(k(qq, qq).mean() + k(pp, pp).mean() - 2 * k(qq, pp).mean())
    return torch.stack(out)


@pytest.mark.parametrize("unbiased", [True, False])
def test_mmd_matches_brute_force_values_and_gradients(unbiased):
    g = torch.Generator().manual_seed(0)
    q = torch.randn(4, 7, 5, dtype=torch.double, generator=g).requires_grad_()
    p = (torch.randn(4, 7, 5, dtype=torch.double, generator=g) + 0.3).requires_grad_()
    mask = torch.rand(4, 7, generator=g) > 0.3
    mask[3] = False
    mask[3, 0] = True  # one valid sample: MMD 0
    a = compute_mmd_per_step(q, p, mask, unbiased=unbiased)
    b = _reference_mmd(q, p, mask, unbiased)
    torch.testing.assert_close(a, b)
    assert a[3] == 0
    ga = torch.autograd.grad(a.sum(), (q, p))
    gb = torch.autograd.grad(b.sum(), (q, p))
    for x, y in zip(ga, gb):
        torch.testing.assert_close(x, y)
    assert torch.autograd.gradcheck(lambda q, p: compute_mmd_per_step(q, p, mask, unbiased=unbiased),
                                    (q, p))


def test_mmd_zero_for_identical_and_same_distribution_and_grows_with_shift():
    g = torch.Generator().manual_seed(1)
    q = torch.randn(300, 16, generator=g)
    # identical sample sets: the V-statistic is exactly 0
    assert abs(float(compute_mmd(q, q.clone(), unbiased=False))) < 1e-5
    # two samples of one distribution: the unbiased estimate is ~0
    p = torch.randn(300, 16, generator=g)
    base = float(compute_mmd(q, p))
    assert abs(base) < 5e-3
    vals = [float(compute_mmd(q, p + s)) for s in (0.25, 0.5, 1.0, 2.0)]
    assert vals[0] > abs(base) * 3
    assert all(b > a for a, b in zip(vals, vals[1:]))
    assert all(float(compute_mmd(q, p + s, unbiased=False)) >= 0 for s in (0.0, 1.0))


def test_mmd_ignores_masked_samples_even_if_non_finite():
    g = torch.Generator().manual_seed(2)
    q = torch.randn(3, 6, 4, generator=g)
    p = torch.randn(3, 6, 4, generator=g)
    mask = torch.ones(3, 6, dtype=torch.bool)
    mask[:, 4:] = False
    ref = compute_mmd_per_step(q[:, :4], p[:, :4])
    q2, p2 = q.clone(), p.clone()
    q2[:, 4:] = 1e4
    p2[:, 4:] = -3e3
    torch.testing.assert_close(compute_mmd_per_step(q2, p2, mask), ref)


def test_weighted_cel_with_unit_weights_equals_cel():
    g = torch.Generator().manual_seed(3)
    logits = torch.randn(5, 4, 3, generator=g)
    targets = torch.randint(0, 3, (5, 4), generator=g)
    mask = torch.ones(5, 4, dtype=torch.bool)
    mask[3:, 1] = False
    targets[3:, 1] = 77  # garbage on padding must be ignored
    plain = compute_weighted_cel_per_frame(logits, targets, mask)
    unit = compute_weighted_cel_per_frame(logits, targets, mask, torch.ones(3))
    torch.testing.assert_close(plain, unit)
    ce = F.cross_entropy(logits[mask], targets[mask], reduction="none")
    torch.testing.assert_close(plain[mask], ce)
    assert (plain[~mask] == 0).all()
    w = torch.tensor([0.5, 2.0, 3.0])
    weighted = compute_weighted_cel_per_frame(logits, targets, mask, w)
    torch.testing.assert_close(weighted[mask], ce * w[targets[mask]])


def test_combine_losses_is_mean_over_valid_frames():
    mask = torch.tensor([[True, True], [True, False]])
    recon = torch.tensor([[1.0, 2.0], [3.0, float("nan")]])
    cel = torch.tensor([[0.5, 0.5], [0.5, float("inf")]])
    mmd = torch.tensor([0.3, 0.6])
    out = combine_losses(mask, recon, mmd, 2.0, cel)
    assert out["recon"].item() == pytest.approx(2.0)
    assert out["cel"].item() == pytest.approx(0.5)
    assert out["mmd"].item() == pytest.approx((2 * 0.3 + 1 * 0.6) / 3)
    assert out["loss"].item() == pytest.approx(2.0 + 2.0 * 0.4 + 0.5)


def test_recon_is_summed_over_dofs_by_default_and_averaged_as_an_option():
    """Thesis eq. 2.1: c(x, y) = ||x - y||^2 per step (model.recon=sum); model.recon=mean divides by D."""
    from regen_bench.nets.losses import compute_recon_per_frame

    x = torch.zeros(2, 1, 3)
    x_hat = torch.tensor([[[1.0, 2.0, 2.0]], [[0.0, 0.0, 3.0]]])
    assert compute_recon_per_frame(x, x_hat).flatten().tolist() == [9.0, 9.0]
    assert compute_recon_per_frame(x, x_hat, "mean").flatten().tolist() == [3.0, 3.0]
    with pytest.raises(ValueError, match="model.recon"):
        compute_recon_per_frame(x, x_hat, "median")
