"""Batched training: the members of one search advance in the same optimiser step.

A member is one fit of :func:`~regen_bench.nets.train.train_rwae` or
:func:`~regen_bench.nets.train.train_classifier`: its own hyper-parameters
(lr, lambda, dropout, D_z), seed, training and validation sets. Members are
initialised exactly as the solo fit (same seed, same constructor), their
parameters stacked (:mod:`regen_bench.nets.batched`) and trained by one
fused Adam with one parameter group per member (per-member learning rate
and step count; a member without a batch in a step has no gradient and is
skipped). Each member keeps its own data order, dropout and noise streams,
validation, best checkpoint, patience, and failure: a non-finite loss fails
that member only and the others go on. The results equal the solo fits'
within float rounding (tests/test_nets_batched.py states the tolerance).
"""

from __future__ import annotations

import inspect
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from .agents import check_agent_set
from .batched import (compute_classifier_losses, compute_member_losses, draw_noise, pad_params,
                      unpad_params)
from .classifier import Classifier
from .data import DeviceSet, SequenceSet, check_targets, check_weights
from .rwae import RWAE
from .train import (_TERMS, NetParams, TrainConfig, TrainResult, _adam_kwargs, _fork_rng,
                    _validate_common, last_checkpoint, resolve_device)

__all__ = ["Member", "train_members"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Member:
    """One fit of a batch: hyper-parameters, seed, data (val None: select on the training loss)."""

    params: NetParams
    seed: int
    train: SequenceSet
    val: SequenceSet | None = None
    desc: str = ""


class _State:
    """A member's model, stacked-parameter leaves, streams and early-stopping bookkeeping."""

    def __init__(self, j: int, m: Member, model, d_max: int, n_classes: int, dev, sets: dict,
                 need_targets: bool):
        self.j, self.member, self.model = j, m, model
        self.d_z = getattr(model, "latent_dim", 0)
        self.leaves = {k: v.requires_grad_() for k, v in
                       pad_params(model.state_dict(), self.d_z, d_max, n_classes).items()}
        self.gen = torch.Generator(device=dev)
        if dev.type == "cpu":  # continue the solo fit's global stream after its initialisation
            self.gen.set_state(torch.get_rng_state())
        else:
            self.gen.manual_seed(m.seed)
        self.shuffle = np.random.default_rng(m.seed + 1)
        self.tr = _device_set(sets, m.train, dev, need_targets)
        self.va = None if m.val is None else _device_set(sets, m.val, dev, need_targets)
        self.history: list[dict] = []
        self.best_state = None
        self.best_epoch, self.best_loss, self.since_best = -1, math.inf, 0
        self.status, self.reason, self.active = "done", "", True
        self.perm = None
        self.acc, self.n_frames = None, 0.0


def _device_set(sets: dict, data: SequenceSet, dev, need_targets: bool) -> DeviceSet:
    key = id(data)
    if key not in sets:
        sets[key] = (data, DeviceSet(data, dev, need_targets))  # keep data alive: id stays unique
    return sets[key][1]


def _rwae_options(p: NetParams) -> dict:
    """The NetParams fields the RWAE constructor takes besides the sizes (``mmd_scale_by_dim``,
    and any loss option such as ``recon``), so a member is built exactly as ``train_rwae`` builds it."""
    sizes = {"self", "n_dofs", "latent_dim", "hidden", "n_classes", "dropout", "lam"}
    names = set(inspect.signature(RWAE.__init__).parameters) - sizes
    return {k: getattr(p, k) for k in sorted(names) if hasattr(p, k)}


def _build_states(kind, members, cfg, n_classes, dev, need_targets):
    d_max = max(m.params.latent_dim for m in members) if kind == "rwae" else 0
    states, sets = [], {}
    for j, m in enumerate(members):
        with _fork_rng(dev):
            torch.manual_seed(m.seed)
            p = m.params
            if kind == "rwae":
                model = RWAE(m.train.n_dofs, p.latent_dim, p.hidden, n_classes, p.dropout, p.lam,
                             **_rwae_options(p)).to(dev)
            else:
                model = Classifier(m.train.n_dofs, n_classes, p.hidden, p.dropout).to(dev)
            states.append(_State(j, m, model, d_max, n_classes, dev, sets, need_targets))
    return states, d_max


class _Stack:
    """The stacked view of a subset of members for one forward pass."""

    def __init__(self, kind: str, d_max: int, n_classes: int, hidden: int):
        self.kind, self.d_max = kind, d_max
        self.dims = {"hidden": hidden, "n_classes": n_classes, "d_max": d_max}

    def losses(self, part, batches, weights, training: bool, gens, agents=None):
        """part: states; batches: per member (x, mask, y) time-major; agents: per member its
        ``(N_j,)`` agent ids (agent-specific RWAEs) or None.

        Returns (terms ``(M',)`` each, valid frames per member ``(M',)``).
        """
        if self.kind == "classifier":
            return compute_classifier_losses([s.leaves for s in part], batches,
                                             [s.member.params.dropout for s in part], gens,
                                             training, weights)
        t_max = max(b[0].shape[0] for b in batches)
        n_max = max(b[0].shape[1] for b in batches)
        like = batches[0][0]
        x = like.new_zeros(t_max, len(part), n_max, like.shape[2])
        mask = torch.zeros(t_max, len(part), n_max, dtype=torch.bool, device=like.device)
        y = None if batches[0][2] is None else torch.zeros(t_max, len(part), n_max,
                                                             dtype=torch.int64, device=like.device)
        for j, (xb, mb, yb) in enumerate(batches):
            x[:xb.shape[0], j, :xb.shape[1]] = xb
            mask[:xb.shape[0], j, :xb.shape[1]] = mb
            if y is not None:
                y[:xb.shape[0], j, :xb.shape[1]] = yb
        ids = None
        agent_dofs = getattr(part[0].model, "agent_dofs", None)
        if agent_dofs is not None:  # padded sequence slots: agent 0, masked out of every term
            ids = torch.zeros(len(part), n_max, dtype=torch.int64, device=like.device)
            for j, a in enumerate(agents):
                ids[j, :a.shape[0]] = a
        spec = [(s.member.params.dropout, s.d_z) for s in part]
        noise = draw_noise(spec, [b[0].shape[:2] for b in batches], self.dims, training, gens, x)
        p = {k: torch.stack([s.leaves[k] for s in part]) for k in part[0].leaves}
        lam = x.new_tensor([s.member.params.lam for s in part])
        factor = x.new_tensor([2.0 * s.d_z if s.member.params.mmd_scale_by_dim else 1.0
                               for s in part])
        terms, _ = compute_member_losses(p, x, mask, y, weights, noise, self.d_max, lam, factor,
                                         getattr(part[0].model, "recon", None), ids, agent_dofs,
                                         getattr(part[0].model, "cls_weight", 1.0))
        return terms, mask.sum((0, 2))


def _train_epoch(stack, active, opt, cfg, weights, epoch):
    """One epoch of every active member; marks members whose training loss is non-finite."""
    for s in active:
        s.perm = s.shuffle.permutation(s.tr.n)
        s.acc, s.n_frames = None, 0.0
    n_batches = max(math.ceil(s.tr.n / cfg.batch_size) for s in active)
    for b in range(n_batches):
        start = b * cfg.batch_size
        part = [s for s in active if s.active and start < s.tr.n]
        if not part:
            break
        idxs = [s.perm[start:start + cfg.batch_size] for s in part]
        batches = [s.tr.batch(i) for s, i in zip(part, idxs)]
        agents = [s.tr.agents_of(i) for s, i in zip(part, idxs)]
        terms, nv = stack.losses(part, batches, weights, True, [s.gen for s in part], agents)
        loss = terms["loss"]
        finite = torch.isfinite(loss)
        opt.zero_grad(set_to_none=True)
        for s, ok, v in zip(part, finite.tolist(), loss.detach().tolist()):
            if not ok:
                s.status, s.active = "failed", False
                s.reason = f"non-finite training loss ({v}) at epoch {epoch}, batch {b}"
        torch.where(finite, loss, torch.zeros_like(loss)).sum().backward()
        for s, ok in zip(part, finite.tolist()):
            if not ok:
                for leaf in s.leaves.values():
                    leaf.grad = None
        opt.step()
        present = [k for k in _TERMS if k in terms]
        vec = torch.stack([terms[k].detach() for k in present], 1) * nv.unsqueeze(1)
        for s, row, n in zip(part, vec, nv.tolist()):
            s.acc = row if s.acc is None else s.acc + row
            s.n_frames += float(n)
    return present


@torch.no_grad()
def _validate(stack, states, weights, chunk: int) -> dict:
    """Deterministic validation of each member on its own set (solo ``_evaluate``)."""
    gens = {}
    for s in states:
        gens[s.j] = torch.Generator(device=s.va.x.device)
        gens[s.j].manual_seed(0)
    sums = {s.j: dict.fromkeys(_TERMS, 0.0) for s in states}
    frames = dict.fromkeys(gens, 0.0)
    present = []
    for start in range(0, max(s.va.n for s in states), chunk):
        part = [s for s in states if start < s.va.n]
        idxs = [np.arange(start, min(s.va.n, start + chunk)) for s in part]
        batches = [s.va.batch(i) for s, i in zip(part, idxs)]
        agents = [s.va.agents_of(i) for s, i in zip(part, idxs)]
        terms, nv = stack.losses(part, batches, weights, False, [gens[s.j] for s in part], agents)
        present = [k for k in _TERMS if k in terms]
        vals = {k: terms[k].tolist() for k in present}
        for i, (s, n) in enumerate(zip(part, nv.tolist())):
            frames[s.j] += float(n)
            for k in present:
                sums[s.j][k] += vals[k][i] * float(n)
    return {j: {k: (sums[j][k] / max(frames[j], 1.0) if k in present else math.nan)
                for k in _TERMS} for j in gens}


def _end_epoch(s: _State, present, ev, epoch, patience, kind):
    """History rows, best checkpoint and patience of one member after an epoch."""
    tr_vals = dict(zip(present, (s.acc / max(s.n_frames, 1.0)).tolist()))
    s.history.append({"epoch": epoch, "split": "train",
                      **{k: tr_vals.get(k, math.nan) for k in _TERMS}})
    if ev is not None:
        s.history.append({"epoch": epoch, "split": "val", **{k: ev[k] for k in _TERMS}})
        score = ev["loss"]
    else:
        score = tr_vals["loss"]
    if not math.isfinite(score):
        s.status, s.active = "failed", False
        s.reason = f"non-finite validation loss ({score}) at epoch {epoch}"
        return
    if score < s.best_loss:
        s.best_loss, s.best_epoch, s.since_best = score, epoch, 0
        s.best_state = {k: v.detach().clone() for k, v in s.leaves.items()}
    else:
        s.since_best += 1
    if patience is not None and s.since_best > patience:
        log.info("%s: early stop at epoch %d (best %d, %.5f)", s.member.desc or kind, epoch,
                 s.best_epoch, s.best_loss)
        s.active = False


def _finish(s: _State, d_max: int, n_classes: int, kind: str, seconds: float, keep: str = "best") -> TrainResult:
    last = keep == "last" and s.status == "done"
    if last:  # the weights where training stopped
        s.best_epoch, s.best_loss = last_checkpoint(s.history)
    state = s.leaves if last or s.best_state is None else s.best_state
    s.model.load_state_dict(unpad_params(state, s.d_z, d_max, n_classes))
    model = s.model.cpu().eval()
    name = s.member.desc or kind
    if s.status == "failed":
        log.warning("%s failed: %s", name, s.reason)
    else:
        log.info("%s: best epoch %d, loss %.5f, %.1f s", name, s.best_epoch, s.best_loss, seconds)
    return TrainResult(model=model, status=s.status, reason=s.reason, best_epoch=s.best_epoch,
                       best_val_loss=float(s.best_loss), history=s.history, seconds=seconds)


def _check_members(kind, members, cfg, n_classes):
    if not members:
        raise ValueError("train_members: no members given")
    if kind not in ("rwae", "classifier"):
        raise ValueError(f"train_members: kind must be 'rwae' or 'classifier'; got {kind!r}")
    first = members[0]
    for i, m in enumerate(members):
        _validate_common(m.train, m.val, cfg)
        if m.train.n_dofs != first.train.n_dofs or m.params.hidden != first.params.hidden:
            raise ValueError(f"train_members: member {i} has {m.train.n_dofs} DOFs and hidden "
                             f"{m.params.hidden}; member 0 has {first.train.n_dofs} and "
                             f"{first.params.hidden} (members stack: they must agree)")
        shared = {k: v for k, v in _rwae_options(m.params).items() if k != "mmd_scale_by_dim"}
        first_shared = {k: v for k, v in _rwae_options(first.params).items()
                        if k != "mmd_scale_by_dim"}
        if kind == "rwae" and shared != first_shared:  # e.g. recon: one reduction per stack
            raise ValueError(f"train_members: member {i} has options {shared}, member 0 "
                             f"{first_shared} (members stack: they must agree)")
        if n_classes:
            check_targets(m.train, n_classes, f"member {i} train")
            check_targets(m.val, n_classes, f"member {i} val")
        if kind == "rwae":
            check_agent_set(m.params.agent_dofs, m.train, f"member {i} train")
            check_agent_set(m.params.agent_dofs, m.val, f"member {i} val")


def train_members(kind: str, members: list[Member], cfg: TrainConfig = TrainConfig(),
                  n_classes: int = 0, class_weights=None) -> list[TrainResult]:
    """Train every member in one batched loop; one :class:`TrainResult` per member, in order.

    kind ``"rwae"`` (``n_classes`` 0: plain RWAE, >= 2: MTL RWAE) or
    ``"classifier"`` (``n_classes`` >= 2). ``cfg`` gives epochs, batch size,
    patience, device and the progress bar (its seed is unused: each member
    has its own). Member j's result equals ``train_rwae`` /
    ``train_classifier`` on ``(m.train, m.val, m.params, cfg with seed=m.seed)``.
    """
    _check_members(kind, members, cfg, n_classes)
    if (kind == "classifier" and n_classes < 2) or n_classes < 0 or n_classes == 1:
        raise ValueError(f"n_classes must be 0 (plain RWAE) or >= 2 (classifier: >= 2); "
                         f"got {n_classes} for {kind}")
    t0 = time.perf_counter()
    dev = resolve_device(cfg.device)
    weights = check_weights(class_weights, n_classes, dev) if n_classes else None
    states, d_max = _build_states(kind, members, cfg, n_classes, dev, n_classes > 0)
    stack = _Stack(kind, d_max, n_classes, members[0].params.hidden)
    opt = torch.optim.Adam([{"params": list(s.leaves.values()), "lr": s.member.params.lr}
                            for s in states], **_adam_kwargs(dev))
    chunk = cfg.batch_size if kind == "rwae" else 256
    bar = tqdm(range(cfg.epochs), desc=cfg.desc or f"{kind} x{len(members)}",
               disable=not cfg.progress, leave=False, dynamic_ncols=True)
    for epoch in bar:
        active = [s for s in states if s.active]
        if not active:
            break
        present = _train_epoch(stack, active, opt, cfg, weights, epoch)
        ok = [s for s in active if s.active]
        with_val = [s for s in ok if s.va is not None]
        evs = _validate(stack, with_val, weights, chunk) if with_val else {}
        for s in ok:
            _end_epoch(s, present, evs.get(s.j), epoch, cfg.patience, kind)
        bar.set_postfix(active=sum(s.active for s in states))
    bar.close()
    seconds = time.perf_counter() - t0
    return [_finish(s, d_max, n_classes, kind, seconds, cfg.keep) for s in states]
