"""Separate per-timestep interaction classifier ("CL", thesis Table 4.2).

A one-layer LSTM over the observed agent's (normalised) joints, then
``Dropout -> Linear -> softmax`` at every timestep. The LSTM is causal, so
the fused whole-sequence ``nn.LSTM`` call used in training equals running
:meth:`Classifier.step` frame by frame.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

from .losses import combine_losses, compute_weighted_cel_per_frame
from .layers import FastDropout
from .rwae import _eval_mode, to_time_major

__all__ = ["Classifier"]


class Classifier(nn.Module):
    """LSTM classifier: ``(n_seq, n_steps, D) -> (n_seq, n_steps, K)``.

    n_dofs: D; n_classes: K (>= 2); hidden: LSTM width; dropout: on the
    input frames and on the LSTM output (one probability).
    """

    def __init__(self, n_dofs: int, n_classes: int, hidden: int = 64, dropout: float = 0.1):
        super().__init__()
        if n_dofs < 1 or n_classes < 2 or hidden < 1:
            raise ValueError(f"Classifier needs n_dofs >= 1, n_classes >= 2, hidden >= 1; got "
                             f"{n_dofs}, {n_classes}, {hidden}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1); got {dropout}")
        self.config = dict(n_dofs=int(n_dofs), n_classes=int(n_classes), hidden=int(hidden),
                           dropout=float(dropout))
        self.n_dofs, self.n_classes, self.hidden = n_dofs, n_classes, hidden
        self.in_drop = FastDropout(dropout)
        self.lstm = nn.LSTM(n_dofs, hidden, num_layers=1)
        self.out_drop = FastDropout(dropout)
        self.out = nn.Linear(hidden, n_classes)

    def forward_tm(self, x_tm: torch.Tensor) -> torch.Tensor:
        """x_tm ``(T, N, D)`` -> logits ``(T, N, K)``."""
        h, _ = self.lstm(self.in_drop(x_tm))
        return self.out(self.out_drop(h))

    def compute_loss_tm(self, x_tm: torch.Tensor, mask_tm: torch.Tensor,
                        targets_tm: torch.Tensor, class_weights: torch.Tensor | None = None,
                        **_unused):
        """Weighted CEL (eq. 3.2) averaged over valid frames. Returns (terms, logits)."""
        logits = self.forward_tm(x_tm)
        cel = compute_weighted_cel_per_frame(logits, targets_tm, mask_tm, class_weights)
        return combine_losses(mask_tm, cel=cel), {"logits": logits}

    def predict_proba(self, x) -> np.ndarray:
        """x ``(n_steps, D)`` or ``(n_seq, n_steps, D)`` -> probabilities ``(..., K)`` float64."""
        x_tm, single = to_time_major(x, self.n_dofs, "x", next(self.parameters()).device)
        with torch.inference_mode(), _eval_mode(self):
            p = torch.softmax(self.forward_tm(x_tm), -1).transpose(0, 1)
        p = p.double().cpu().numpy()
        return p[0] if single else p

    def initial_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """LSTM (h, c), each ``(1, 1, hidden)`` zeros."""
        dev = next(self.parameters()).device
        return (torch.zeros(1, 1, self.hidden, device=dev),
                torch.zeros(1, 1, self.hidden, device=dev))

    def step(self, x_t, state):
        """One online step (eval numerics). x_t ``(D,)``.

        Returns ``(None, probs (K,) float64, new_state)``; ``state`` is not modified.
        """
        h0, c0 = state
        x = torch.as_tensor(np.asarray(x_t, dtype=np.float32), device=h0.device)
        if x.shape != (self.n_dofs,):
            raise ValueError(f"x_t must be ({self.n_dofs},); got {tuple(x.shape)}")
        with torch.inference_mode():
            h, new_state = self.lstm(x.view(1, 1, -1), (h0, c0))
            probs = torch.softmax(self.out(h[0, 0]), -1)
        return None, probs.double().cpu().numpy(), new_state
