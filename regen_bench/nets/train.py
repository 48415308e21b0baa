"""Training and evaluation of the RWAE variants and the classifier.

Plain arrays and dataclasses in, a :class:`TrainResult` out; no Hydra.
Adam, mini-batches (default 40), validation after every epoch, the best
checkpoint by validation loss, optional patience-based early stopping.
A non-finite loss ends the run with ``status="failed"`` and a reason
instead of raising. The same seed gives the same losses on the CPU.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn as nn
from tqdm.auto import tqdm

from .agents import check_agent_set, compute_agent_recon_mse
from .classifier import Classifier
from .data import DeviceSet, SequenceSet, check_targets, check_weights
from .rwae import RWAE

__all__ = [
    "SequenceSet",
    "NetParams",
    "TrainConfig",
    "TrainResult",
    "train_rwae",
    "train_classifier",
    "evaluate_rwae",
    "evaluate_classifier",
    "limit_threads",
    "resolve_device",
]

log = logging.getLogger(__name__)

# Sequences per evaluation forward pass. The MMD of a chunk costs O(T (2N)^2),
# so chunks of the training batch size keep evaluation linear in the set size
# (200 sequences: 37 ms instead of 159 ms in one chunk of 256) and estimate the
# MMD on the same sample size as training does.
EVAL_CHUNK = 40


# ------------------------------------------------------------------- config
@dataclass(frozen=True)
class NetParams:
    """The Table A.1 knobs (D_z, lambda, alpha, p_dropout) plus the MLP/LSTM width and the RWAE's
    options (``agent_dofs``: None = one input/output layer for both agents, or per-agent DOFs
    ``(D_o, D_c)`` for agent-specific layers, see :mod:`regen_bench.nets.agents`)."""

    latent_dim: int = 16
    lam: float = 1.0
    lr: float = 1e-3
    dropout: float = 0.1
    hidden: int = 64
    mmd_scale_by_dim: bool = True
    recon: str = "sum"
    agent_dofs: tuple[int, ...] | None = None
    cls_weight: float = 1.0


@dataclass(frozen=True)
class TrainConfig:
    """How to train: epochs, batch size, early stopping (None = off), seed, device.

    progress: show a tqdm bar (epoch, losses); desc: its label. compile:
    ``torch.compile`` the RWAE's MMD kernel (about 15 % off a CPU training
    step; costs a one-off build of several seconds per process, cached on
    disk by torch; needs a C++ compiler) - worth it for long runs, off in tests.
    """

    epochs: int = 750
    batch_size: int = 40
    patience: int | None = None
    seed: int = 0
    device: str = "cpu"
    progress: bool = False
    desc: str = ""
    compile: bool = False
    keep: str = "best"   # best: the lowest validation (else training) loss | last: the final epoch's weights


@dataclass
class TrainResult:
    """Outcome of one training run.

    model: best checkpoint (by validation loss; by training loss without a
    validation set; the final epoch's weights with ``TrainConfig.keep="last"``) on the CPU in eval mode. status: ``"done"`` or
    ``"failed"`` (then ``reason`` says why; the model is the best checkpoint
    before the failure, or the weights just before the failing step if no
    epoch completed). best_epoch:
    0-based (-1 if none); best_val_loss: inf if none. history: one dict per
    epoch and split (``epoch, split, loss, recon, mmd, cel``; NaN for absent
    terms; "train" rows are the mean over the epoch's batches in training
    mode, "val" rows the deterministic evaluation after the epoch).
    """

    model: nn.Module
    status: str
    reason: str
    best_epoch: int
    best_val_loss: float
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def limit_threads(n: int) -> int:
    """Use ``n`` intra-op CPU threads in this process; returns the previous count."""
    if n < 1:
        raise ValueError(f"limit_threads: n must be >= 1; got {n}")
    prev = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        torch.set_num_interop_threads(int(n))
    except RuntimeError:  # only settable before the first parallel region
        pass
    return prev


def resolve_device(device: str | torch.device) -> torch.device:
    """``"cpu"``/``"cuda"``/``"cuda:i"`` -> device; ValueError if CUDA is absent."""
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={device!r} was asked for but CUDA is not available")
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"device must be 'cpu' or 'cuda[:i]'; got {device!r}")
    return dev


_TERMS = ("loss", "recon", "mmd", "cel")


@torch.no_grad()
def _evaluate(model: nn.Module, ds: DeviceSet, weights, seed: int = 0,
              chunk: int = EVAL_CHUNK) -> dict[str, float]:
    """Deterministic pass (eval mode; RWAE: z = mu, seeded prior samples)."""
    was = model.training
    model.eval()
    gen = torch.Generator(device=ds.x.device)
    gen.manual_seed(seed)
    sums = dict.fromkeys(_TERMS, 0.0)
    n_frames = 0.0
    correct = 0.0
    try:
        for start in range(0, ds.n, chunk):
            idx = np.arange(start, min(ds.n, start + chunk))
            xb, mb, yb = ds.batch(idx)
            terms, out = model.compute_loss_tm(xb, mb, yb, weights, sample=False,
                                               prior_eps_generator=gen, **_agents_kw(model, ds, idx))
            nv = float(mb.sum())
            n_frames += nv
            for k, v in terms.items():
                sums[k] += float(v) * nv
            if "logits" in out and yb is not None:
                correct += float(((out["logits"].argmax(-1) == yb) & mb).sum())
    finally:
        model.train(was)
    n = max(n_frames, 1.0)
    res = {k: (sums[k] / n if k in terms else math.nan) for k in _TERMS}
    res["accuracy"] = correct / n if "logits" in out else math.nan
    return res


def _fit(model: nn.Module, train: SequenceSet, val: SequenceSet | None, lr: float,
         cfg: TrainConfig, dev: torch.device, weights, need_targets: bool,
         kind: str) -> TrainResult:
    t0 = time.perf_counter()
    if isinstance(model, RWAE):
        model.compile_kernels = bool(cfg.compile)
    tr = DeviceSet(train, dev, need_targets)
    va = None if val is None else DeviceSet(val, dev, need_targets)
    opt = torch.optim.Adam(model.parameters(), lr=lr, **_adam_kwargs(dev))
    shuffle = np.random.default_rng(cfg.seed + 1)  # explicit, independent of torch's stream
    history: list[dict] = []
    best_state = None
    best_epoch, best_loss, since_best = -1, math.inf, 0
    status, reason = "done", ""
    bar = tqdm(range(cfg.epochs), desc=cfg.desc or kind, disable=not cfg.progress,
               leave=False, dynamic_ncols=True)
    for epoch in bar:
        model.train()
        perm = shuffle.permutation(tr.n)
        acc = None
        n_frames = 0.0
        for start in range(0, tr.n, cfg.batch_size):
            idx = perm[start:start + cfg.batch_size]
            xb, mb, yb = tr.batch(idx)
            terms, _ = model.compute_loss_tm(xb, mb, yb, weights, **_agents_kw(model, tr, idx))
            loss = terms["loss"]
            if not bool(torch.isfinite(loss)):
                status, reason = "failed", (f"non-finite training loss ({float(loss.detach())}) at "
                                            f"epoch {epoch}, batch {start // cfg.batch_size}")
                break
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            nv = mb.sum()
            vec = torch.stack([terms[k].detach() for k in _TERMS if k in terms]) * nv
            acc = vec if acc is None else acc + vec
            n_frames += float(nv)
        if status == "failed":
            break
        present = [k for k in _TERMS if k in terms]
        tr_vals = dict(zip(present, (acc / max(n_frames, 1.0)).tolist()))
        history.append({"epoch": epoch, "split": "train",
                        **{k: tr_vals.get(k, math.nan) for k in _TERMS}})
        if va is not None:
            # RWAE: MMD on batch-sized chunks, as in training; classifier: big chunks
            ev = _evaluate(model, va, weights,
                           chunk=cfg.batch_size if isinstance(model, RWAE) else 256)
            history.append({"epoch": epoch, "split": "val", **{k: ev[k] for k in _TERMS}})
            score = ev["loss"]
        else:
            score = tr_vals["loss"]
        if not math.isfinite(score):
            status, reason = "failed", f"non-finite validation loss ({score}) at epoch {epoch}"
            break
        if score < best_loss:
            best_loss, best_epoch, since_best = score, epoch, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        else:
            since_best += 1
        bar.set_postfix(loss=f"{tr_vals['loss']:.4f}", val=f"{score:.4f}", best=best_epoch)
        if cfg.patience is not None and since_best > cfg.patience:
            log.info("%s: early stop at epoch %d (best %d, %.5f)", kind, epoch, best_epoch,
                     best_loss)
            break
    bar.close()
    if cfg.keep == "last" and status == "done":
        best_epoch, best_loss = last_checkpoint(history)  # the weights where training stopped
    elif best_state is not None:
        model.load_state_dict(best_state)
    model = model.cpu().eval()
    if isinstance(model, RWAE):
        model.compile_kernels = False
    seconds = time.perf_counter() - t0
    if status == "failed":
        log.warning("%s failed: %s", kind, reason)
    else:
        log.info("%s: best epoch %d, loss %.5f, %.1f s", kind, best_epoch, best_loss, seconds)
    return TrainResult(model=model, status=status, reason=reason, best_epoch=best_epoch,
                       best_val_loss=float(best_loss), history=history, seconds=seconds)


def _agents_kw(model: nn.Module, ds: DeviceSet, idx) -> dict:
    """``{"agents": ids}`` for an RWAE on a set with agent ids (agent-specific layers read them), else ``{}``."""
    agents = ds.agents_of(idx) if isinstance(model, RWAE) else None
    return {} if agents is None else {"agents": agents}


def _adam_kwargs(dev: torch.device) -> dict:
    # The fused kernel is one call per step instead of ~10 small ops per
    # parameter (bench: see regen_bench.bench.train); numerically Adam.
    return {"fused": True}


def _validate_common(train: SequenceSet, val: SequenceSet | None, cfg: TrainConfig) -> None:
    if not isinstance(train, SequenceSet):
        raise ValueError(f"train must be a SequenceSet; got {type(train).__name__}")
    if train.n_seq < 1 or not train.mask.any():
        raise ValueError("train has no valid frames")
    if val is not None and (val.n_seq < 1 or not val.mask.any()):
        raise ValueError("val has no valid frames (pass val=None to select on the training loss)")
    if val is not None and val.n_dofs != train.n_dofs:
        raise ValueError(f"val has {val.n_dofs} DOFs, train has {train.n_dofs}")
    if cfg.epochs < 1 or cfg.batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1; got {cfg.epochs}, "
                         f"{cfg.batch_size}")
    if cfg.patience is not None and cfg.patience < 0:
        raise ValueError(f"patience must be None or >= 0; got {cfg.patience}")
    if cfg.keep not in ("best", "last"):
        raise ValueError(f"keep must be 'best' or 'last'; got {cfg.keep!r}")


def last_checkpoint(history: list[dict]) -> tuple[int, float]:
    """(epoch, loss) of the final epoch of a history: its validation loss, else its training loss."""
    last = history[-1]["epoch"]
    rows = {h["split"]: h["loss"] for h in history if h["epoch"] == last}
    return int(last), float(rows.get("val", rows.get("train")))


def _fork_rng(dev: torch.device):
    devices = [dev.index or 0] if dev.type == "cuda" else []
    return torch.random.fork_rng(devices=devices, device_type="cuda")


# -------------------------------------------------------------- public API
def train_rwae(train: SequenceSet, val: SequenceSet | None, params: NetParams = NetParams(),
               cfg: TrainConfig = TrainConfig(), n_classes: int = 0,
               class_weights=None) -> TrainResult:
    """Train a simplified RWAE (``n_classes=0``) or an MTL RWAE (K classes).

    train/val: SequenceSets of ``(n_seq, T_max, D)`` frames (both agents'
    sequences for one shared encoder); targets needed when ``n_classes > 0``.
    class_weights: ``(K,)`` CEL weights (inverse class frequency for SegW)
    or None (= 1). The loss is eq. 3.2 averaged over valid frames.
    """
    _validate_common(train, val, cfg)
    if n_classes < 0 or n_classes == 1:
        raise ValueError(f"n_classes must be 0 (plain RWAE) or >= 2; got {n_classes}")
    if n_classes:
        check_targets(train, n_classes, "train")
        check_targets(val, n_classes, "val")
    check_agent_set(params.agent_dofs, train, "train")
    check_agent_set(params.agent_dofs, val, "val")
    dev = resolve_device(cfg.device)
    weights = check_weights(class_weights, n_classes, dev) if n_classes else None
    with _fork_rng(dev):
        torch.manual_seed(cfg.seed)
        model = RWAE(train.n_dofs, params.latent_dim, params.hidden, n_classes, params.dropout,
                     params.lam, params.mmd_scale_by_dim, params.recon, params.agent_dofs,
                     params.cls_weight).to(dev)
        return _fit(model, train, val, params.lr, cfg, dev, weights, n_classes > 0,
                    "mtl_rwae" if n_classes else "rwae")


def train_classifier(train: SequenceSet, val: SequenceSet | None, params: NetParams = NetParams(),
                     cfg: TrainConfig = TrainConfig(), n_classes: int = 2,
                     class_weights=None) -> TrainResult:
    """Train the separate LSTM classifier on ``(n_seq, T_max, D)`` frames.

    Uses ``params.lr``, ``params.dropout`` and ``params.hidden``; the loss
    (and ``best_val_loss``) is the weighted CEL averaged over valid frames.
    """
    _validate_common(train, val, cfg)
    if n_classes < 2:
        raise ValueError(f"n_classes must be >= 2; got {n_classes}")
    check_targets(train, n_classes, "train")
    check_targets(val, n_classes, "val")
    dev = resolve_device(cfg.device)
    weights = check_weights(class_weights, n_classes, dev)
    with _fork_rng(dev):
        torch.manual_seed(cfg.seed)
        model = Classifier(train.n_dofs, n_classes, params.hidden, params.dropout).to(dev)
        return _fit(model, train, val, params.lr, cfg, dev, weights, True, "classifier")


def evaluate_rwae(model: RWAE, data: SequenceSet, class_weights=None,
                  batch_size: int = EVAL_CHUNK) -> dict[str, float]:
    """Deterministic metrics of an RWAE on a set (eval mode, z = mu).

    The set is processed in chunks of ``batch_size`` sequences in order (the
    MMD is estimated per chunk and step, as in training).
    Returns ``loss`` (eq. 3.2 per valid frame, with ``class_weights``),
    ``recon`` (the loss term: summed or averaged over DOFs per ``model.recon``),
    ``recon_mse`` (per DOF and frame, whatever ``model.recon``), ``mmd`` (encoder means vs seeded prior
    samples), ``cel`` (with ``class_weights``; NaN without a head) and
    ``accuracy`` (per frame; NaN without a head).
    """
    if not isinstance(model, RWAE):
        raise ValueError(f"evaluate_rwae expects an RWAE; got {type(model).__name__}")
    if data.n_dofs != model.n_dofs:
        raise ValueError(f"data has {data.n_dofs} DOFs, the model expects {model.n_dofs}")
    dev = next(model.parameters()).device
    if model.n_classes:
        check_targets(data, model.n_classes, "data")
    check_agent_set(model.agent_dofs, data, "data")
    weights = check_weights(class_weights, model.n_classes, dev) if model.n_classes else None
    ev = _evaluate(model, DeviceSet(data, dev, model.n_classes > 0), weights, chunk=batch_size)
    if model.agent_dofs is None:
        per_dof = float(model.n_dofs) if model.recon == "sum" else 1.0
        recon_mse = ev["recon"] / per_dof
    else:
        recon_mse = compute_agent_recon_mse(model, data)
    return {"loss": ev["loss"], "recon": ev["recon"], "recon_mse": recon_mse,
            "mmd": ev["mmd"], "cel": ev["cel"],
            "accuracy": ev["accuracy"]}


def evaluate_classifier(model: Classifier, data: SequenceSet, class_weights=None,
                        batch_size: int = 256) -> dict[str, float]:
    """Classifier metrics: ``loss`` (= ``cel``, weighted) and per-frame ``accuracy``."""
    if not isinstance(model, Classifier):
        raise ValueError(f"evaluate_classifier expects a Classifier; got {type(model).__name__}")
    if data.n_dofs != model.n_dofs:
        raise ValueError(f"data has {data.n_dofs} DOFs, the model expects {model.n_dofs}")
    check_targets(data, model.n_classes, "data")
    dev = next(model.parameters()).device
    weights = check_weights(class_weights, model.n_classes, dev)
    ev = _evaluate(model, DeviceSet(data, dev, True), weights, chunk=batch_size)
    return {"loss": ev["loss"], "cel": ev["cel"], "accuracy": ev["accuracy"]}
