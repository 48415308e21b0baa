"""``generator=regressor``: a causal recurrent network from the observed agent's past to the robot's present.

:class:`RecurrentRegressor`: one LSTM layer (``model.hidden`` units, the
thesis's size class, as the CL classifier) over the observed agent's
normalised frames, then ``Dropout -> Linear`` to the controlled agent's
``D_c`` DOFs at every step; trained with the masked squared error per frame
averaged over DOFs (the Table 4.4 MSE). One model for all interactions: no
classes, no gate, no primitives, no phase. The LSTM is causal, so the output
at step t reads frames ``<= t`` only and the batch pass equals
:meth:`RecurrentRegressor.step` frame by frame.

It trains through the project's own loop (:func:`regen_bench.nets.train._fit`:
Adam, mini-batches, best checkpoint by validation loss, patience) on a
:class:`~regen_bench.nets.SequenceSet` whose frames are ``[observed |
controlled]`` (the model splits them), and its search is the networks'
Optuna protocol (:mod:`regen_bench.methods.generators.regressor_stage`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
import torch.nn as nn

from regen_bench.methods.protocols import GeneratorStep
from regen_bench.nets.io import MODEL_CLASSES
from regen_bench.nets.layers import FastDropout
from regen_bench.nets.losses import combine_losses, compute_recon_per_frame
from regen_bench.nets.rwae import _eval_mode, to_time_major

__all__ = ["RecurrentRegressor", "RegressorGenerator", "train_regressor", "regression_set"]


class RecurrentRegressor(nn.Module):
    """LSTM regressor ``(n_seq, n_steps, D_o) -> (n_seq, n_steps, D_c)``.

    n_observed: D_o; n_controlled: D_c; hidden: LSTM width; dropout: on the
    input frames and the LSTM output. Training frames are ``(T, N, D_o + D_c)``
    time-major: the observed columns are the input, the controlled ones the target.
    """

    def __init__(self, n_observed: int, n_controlled: int, hidden: int = 64, dropout: float = 0.1):
        super().__init__()
        if min(n_observed, n_controlled, hidden) < 1 or not 0.0 <= dropout < 1.0:
            raise ValueError(f"RecurrentRegressor needs n_observed, n_controlled, hidden >= 1 and dropout in "
                             f"[0, 1); got {n_observed}, {n_controlled}, {hidden}, {dropout}")
        self.config = dict(n_observed=int(n_observed), n_controlled=int(n_controlled), hidden=int(hidden),
                           dropout=float(dropout))
        self.n_observed, self.n_controlled, self.hidden = int(n_observed), int(n_controlled), int(hidden)
        self.in_drop = FastDropout(dropout)
        self.lstm = nn.LSTM(n_observed, hidden, num_layers=1)
        self.out_drop = FastDropout(dropout)
        self.out = nn.Linear(hidden, n_controlled)

    def forward_tm(self, x_tm: torch.Tensor) -> torch.Tensor:
        """Observed frames ``(T, N, D_o)`` -> controlled frames ``(T, N, D_c)``."""
        h, _ = self.lstm(self.in_drop(x_tm))
        return self.out(self.out_drop(h))

    def compute_loss_tm(self, x_tm: torch.Tensor, mask_tm: torch.Tensor, targets_tm=None, class_weights=None,
                        **_unused):
        """Frames ``(T, N, D_o + D_c)``: squared error per frame averaged over DOFs and valid frames."""
        pred = self.forward_tm(x_tm[..., :self.n_observed])
        err = compute_recon_per_frame(x_tm[..., self.n_observed:], pred, reduction="mean")
        terms = combine_losses(mask_tm, recon=err)
        return terms, {"prediction": pred}

    def predict(self, x) -> np.ndarray:
        """``(n_steps, D_o)`` or ``(n_seq, n_steps, D_o)`` -> ``(..., D_c)`` float64."""
        x_tm, single = to_time_major(x, self.n_observed, "x", next(self.parameters()).device)
        with torch.inference_mode(), _eval_mode(self):
            y = self.forward_tm(x_tm).transpose(0, 1).double().cpu().numpy()
        return y[0] if single else y

    def initial_state(self):
        """LSTM (h, c), each ``(1, 1, hidden)`` zeros."""
        dev = next(self.parameters()).device
        return torch.zeros(1, 1, self.hidden, device=dev), torch.zeros(1, 1, self.hidden, device=dev)

    def step(self, x_t, state):
        """One online step (eval numerics): ``x_t`` ``(D_o,)`` -> (``(D_c,)`` float64, new state)."""
        x = torch.as_tensor(np.asarray(x_t, dtype=np.float32), device=state[0].device)
        if x.shape != (self.n_observed,):
            raise ValueError(f"x_t must be ({self.n_observed},); got {tuple(x.shape)}")
        with torch.inference_mode():
            h, new_state = self.lstm(x.view(1, 1, -1), state)
            y = self.out(h[0, 0])
        return y.double().cpu().numpy(), new_state


MODEL_CLASSES.setdefault("RecurrentRegressor", RecurrentRegressor)  # save_model / load_model know it


def regression_set(prep, idx):
    """The SequenceSet of recordings ``idx``: frames ``[observed | controlled]`` ``(T_i, D_o + D_c)``."""
    from regen_bench.nets import SequenceSet

    return SequenceSet.from_sequences([np.concatenate([prep.observed[i], prep.controlled[i]], axis=1)
                                       for i in idx])


def train_regressor(train, val, n_observed: int, params, cfg):
    """Train a :class:`RecurrentRegressor` on SequenceSets of :func:`regression_set`.

    params: :class:`~regen_bench.nets.NetParams` (lr, dropout, hidden); cfg:
    :class:`~regen_bench.nets.TrainConfig`. Returns a TrainResult (best val loss: frame MSE).
    """
    from regen_bench.nets.train import _fit, _fork_rng, _validate_common, resolve_device

    _validate_common(train, val, cfg)
    dev = resolve_device(cfg.device)
    with _fork_rng(dev):
        torch.manual_seed(cfg.seed)
        model = RecurrentRegressor(n_observed, train.n_dofs - n_observed, params.hidden, params.dropout).to(dev)
        return _fit(model, train, val, params.lr, cfg, dev, None, False, "regressor")


class RegressorGenerator:
    """The Generator protocol around a :class:`RecurrentRegressor` (the probabilities are not read).

    model: a trained regressor (the cell's: from the regressor stage's search + refit), or None
    and ``fit`` trains one with ``params`` / ``cfg`` (:class:`~regen_bench.nets.NetParams`,
    :class:`~regen_bench.nets.TrainConfig`) on the training recordings.
    """

    name = "regressor"
    has_phase = False

    def __init__(self, model: RecurrentRegressor | None = None, params=None, cfg=None):
        self.model, self.params, self.cfg = model, params, cfg
        self._state = None

    def fit(self, prep, train: Sequence[int]) -> None:
        res = train_regressor(regression_set(prep, train), None, prep.observed[0].shape[1], self.params, self.cfg)
        if res.status != "done":
            raise RuntimeError(f"regressor training failed: {res.reason}")
        self.model = res.model

    def reset(self, initial_command: np.ndarray) -> None:
        self._state = self.model.initial_state()

    def step(self, x: np.ndarray, probs: np.ndarray) -> GeneratorStep:
        y, self._state = self.model.step(x, self._state)
        return GeneratorStep(y, 0, float("nan"))

    def run(self, x: np.ndarray, probs: np.ndarray, initial_command: np.ndarray):
        """``(T, D_o)`` -> (``(T, D_c)``, primitives ``(T,)`` zeros, phases ``(T,)`` NaN): one LSTM pass."""
        T = x.shape[0]
        return self.model.predict(x), np.zeros(T, dtype=np.int64), np.full(T, np.nan)
