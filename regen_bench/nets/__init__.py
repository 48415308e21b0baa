"""Networks of the ReGen pipeline: (MTL) RWAE, separate classifier, training.

Plain arrays and dataclasses in and out (no Hydra)::

    from regen_bench.nets import SequenceSet, NetParams, TrainConfig, train_rwae
    res = train_rwae(train_set, val_set, NetParams(latent_dim=16), TrainConfig(epochs=50),
                     n_classes=4)
    z = res.model.encode(x)                       # (n_steps, D) -> (n_steps, D_z)
    state = res.model.initial_state()
    z_t, probs_t, state = res.model.step(x[0], state)   # online, one frame

    # several fits (e.g. the trials x folds of a search) advanced by one optimiser step
    results = train_members("rwae", [Member(NetParams(latent_dim=8), seed, train_set, val_set),
                                     Member(NetParams(latent_dim=16), seed + 1, train_set, val_set)],
                            TrainConfig(epochs=50))
"""

from .classifier import Classifier
from .io import load_model, save_model
from .members import Member, train_members
from .losses import IMQ_SCALES, compute_mmd, compute_mmd_per_step
from .rwae import RWAE
from .train import (NetParams, SequenceSet, TrainConfig, TrainResult, evaluate_classifier,
                    evaluate_rwae, limit_threads, resolve_device, train_classifier, train_rwae)

__all__ = [
    "RWAE",
    "Classifier",
    "NetParams",
    "TrainConfig",
    "TrainResult",
    "SequenceSet",
    "train_rwae",
    "train_classifier",
    "Member",
    "train_members",
    "evaluate_rwae",
    "evaluate_classifier",
    "save_model",
    "load_model",
    "limit_threads",
    "resolve_device",
    "compute_mmd",
    "compute_mmd_per_step",
    "IMQ_SCALES",
]
