"""Benchmark: ms per training step and per epoch of the networks, solo and batched.

    python -m regen_bench.bench train [--repeats 5] [--out sweeps/bench/] [--json]
    python -m regen_bench.bench.train --ablation     # what each optimisation buys

Each row has ``members``: 1 is the solo step (``train_rwae`` /
``train_classifier``), more is one step of the batched trainer
(:func:`~regen_bench.nets.members.train_members`) advancing that many
members (``--members``, default 15 = 5 trials x 3 folds), timed in the same
interleaved rounds; ``ms_per_member_step`` = ms_per_step / members.

Default sizes: batch 40, 50 steps, 45 DOFs, D_z 16, hidden 64; an epoch is
300 sequences (8 optimiser steps). One thread (the protocol runs jobs in
parallel, one thread each). Writes ``train.csv``, ``train_val.csv`` (one
validation pass over 100 sequences) and, with ``--ablation``,
``train_ablation.csv`` under ``--out``; ``--json`` prints ``{"train": [...rows...],
"val": [...], "protocol_hours_1thread": h}`` to stdout.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from regen_bench.nets.classifier import Classifier
from regen_bench.nets.losses import (combine_losses, compute_mmd_per_step,
                                     compute_recon_per_frame, compute_weighted_cel_per_frame)
from regen_bench.nets import layers as rwae_mod
from regen_bench.nets.rwae import RWAE, SIGMA_FLOOR
from regen_bench.nets.train import (NetParams, SequenceSet, TrainConfig, evaluate_classifier,
                                    evaluate_rwae, train_classifier, train_rwae)

__all__ = ["main", "make_step", "measure_step", "measure_steps", "measure_epoch", "measure_val",
           "protocol_hours", "VARIANTS"]

log = logging.getLogger(__name__)

FIELDS = ["model", "members", "batch", "steps", "dofs", "latent", "ms_per_step",
          "ms_per_member_step", "ms_per_epoch"]
N_CLASSES = 4
EPOCH_SEQS = 300
# Thesis protocol (Appendix A): 9 cells x (5 trials x 3 folds + refit), 750 epochs.
MODELS_PER_CELL = 5 * 3 + 1
EPOCHS = 750
VAL_SEQS = 100  # a 3-fold validation part of ~300 sequences


def _make_batch(batch: int, steps: int, dofs: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    x = torch.from_numpy(rng.standard_normal((steps, batch, dofs)).astype(np.float32))
    mask = torch.ones(steps, batch, dtype=torch.bool)
    y = torch.from_numpy(rng.integers(0, N_CLASSES, (steps, batch)))
    return x, mask, y


def _naive_loss(model: RWAE, x, mask, y, weights=None):
    """Straightforward per-timestep version (everything inside the loop): the baseline."""
    d_z = model.latent_dim
    w_enc = torch.cat([model.enc_z.weight, model.enc_x.weight], dim=1)
    z_prev = x.new_zeros(x.shape[1], d_z)
    rec, cel, mmd = [], [], []
    for t in range(x.shape[0]):
        h = F.dropout(torch.tanh(F.linear(torch.cat([z_prev, x[t]], -1), w_enc,
                                          model.enc_x.bias)), model.p_drop, model.training)
        # (the MLP components' own dropout layers run with bernoulli masks here too)
        mu, s = model.enc_out(h).split(d_z, -1)
        eps = torch.randn_like(mu) if model.training else torch.zeros_like(mu)
        z = mu + (F.softplus(s) + SIGMA_FLOOR) * eps
        mu_p, s_p = model.prior(z_prev).split(d_z, -1)
        zp = mu_p + (F.softplus(s_p) + SIGMA_FLOOR) * torch.randn_like(mu_p)
        parts = [z, z_prev]
        if model.head is not None:
            logits = model.head(z)
            parts.append(torch.softmax(logits, -1))
            cel.append(compute_weighted_cel_per_frame(logits[None], y[t][None], mask[t][None],
                                                      weights)[0])
        rec.append(compute_recon_per_frame(x[t], model.decoder(torch.cat(parts, -1))))
        mmd.append(compute_mmd_per_step(z[None], zp[None], mask[t][None], fused=False)[0])
        z_prev = z
    return combine_losses(mask, torch.stack(rec), torch.stack(mmd), model.lam,
                          torch.stack(cel) if cel else None)


VARIANTS = ("naive", "vectorised", "fused_bptt", "fused_mmd", "fast_dropout", "default",
            "compiled")
VARIANT_HELP = {
    "naive": "everything inside the per-step loop, plain autograd, bernoulli dropout, Adam",
    "vectorised": "x-part precomputed, prior/head/decoder/losses/MMD after the loop "
                  "(autograd recurrence and MMD)",
    "fused_bptt": "+ hand-written forward/backward of the encoder recurrence",
    "fused_mmd": "+ analytic-gradient MMD kernel (one pass per scale, bmm backward)",
    "fast_dropout": "+ integer-slicing dropout masks instead of bernoulli_",
    "default": "+ fused Adam (what train_rwae runs)",
    "compiled": "+ torch.compile'd MMD kernel (TrainConfig(compile=True))",
}


def _build(kind: str, dofs: int, latent: int, hidden: int, variant: str):
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
    torch.manual_seed(0)
    if kind == "classifier":
        model = Classifier(dofs, N_CLASSES, hidden, 0.1)
    else:
        model = RWAE(dofs, latent, hidden, N_CLASSES if kind == "mtl_rwae" else 0, 0.1, 1.0)
        model.use_fused = VARIANTS.index(variant) >= VARIANTS.index("fused_bptt")
        model.fused_mmd = VARIANTS.index(variant) >= VARIANTS.index("fused_mmd")
        model.compile_kernels = variant == "compiled"
    fused_adam = VARIANTS.index(variant) >= VARIANTS.index("default")
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, fused=fused_adam or None)
    return model, opt


def make_member_step(kind: str, members: int, batch: int = 40, steps: int = 50, dofs: int = 45,
                     latent: int = 16, hidden: int = 64):
    """A closure running one batched optimiser step of ``members`` stacked members (same sizes)."""
    from regen_bench.nets.members import Member, _build_states, _Stack
    from regen_bench.nets.train import _adam_kwargs

    rng = np.random.default_rng(0)
    x = rng.standard_normal((batch, steps, dofs)).astype(np.float32)
    data = SequenceSet(x, np.ones(x.shape[:2], bool), rng.integers(0, N_CLASSES, x.shape[:2]))
    n_classes = 0 if kind == "rwae" else N_CLASSES
    net = "classifier" if kind == "classifier" else "rwae"
    specs = [Member(NetParams(latent_dim=latent, hidden=hidden, dropout=0.1), j, data)
             for j in range(members)]
    dev = torch.device("cpu")
    states, d_max = _build_states(net, specs, TrainConfig(), n_classes, dev, n_classes > 0)
    stack = _Stack(net, d_max, n_classes, hidden)
    opt = torch.optim.Adam([{"params": list(s.leaves.values()), "lr": 1e-3} for s in states],
                           **_adam_kwargs(dev))
    idx = np.arange(batch)

    def one():
        batches = [s.tr.batch(idx) for s in states]
        terms, _ = stack.losses(states, batches, None, True, [s.gen for s in states])
        opt.zero_grad(set_to_none=True)
        terms["loss"].sum().backward()
        opt.step()

    return one


def make_step(kind: str, batch: int = 40, steps: int = 50, dofs: int = 45, latent: int = 16,
              hidden: int = 64, variant: str = "default"):
    """A closure running one optimiser step (forward, backward, Adam) on a fixed batch."""
    model, opt = _build(kind, dofs, latent, hidden, variant)
    model.train()
    x, mask, y = _make_batch(batch, steps, dofs)
    naive = variant == "naive" and kind != "classifier"
    fast_drop = VARIANTS.index(variant) >= VARIANTS.index("fast_dropout")

    def one():
        rwae_mod.FAST_CPU_DROPOUT = fast_drop
        try:
            if naive:
                terms = _naive_loss(model, x, mask, y if kind != "rwae" else None)
            else:
                terms, _ = model.compute_loss_tm(x, mask, y if kind != "rwae" else None)
            opt.zero_grad(set_to_none=True)
            terms["loss"].backward()
            opt.step()
        finally:
            rwae_mod.FAST_CPU_DROPOUT = True

    return one


def measure_steps(cases: list[tuple[str, str]], repeats: int = 5, iters: int = 20,
                  **sizes) -> dict[tuple[str, str], float]:
    """Median over ``repeats`` rounds of the mean ms per optimiser step, per (kind, variant).

    variant ``"members=M"``: a batched step of M members (:func:`make_member_step`).

    The cases are interleaved round by round, so load from other processes
    on a shared machine affects them alike.
    """
    steps = {c: (make_member_step(c[0], int(c[1][len("members="):]), **sizes)
                 if c[1].startswith("members=") else make_step(c[0], variant=c[1], **sizes))
             for c in cases}
    for f in steps.values():
        for _ in range(3):
            f()
    times: dict = {c: [] for c in cases}
    for _ in range(repeats):
        for c, f in steps.items():
            n = max(2, iters // 4) if c[1] == "naive" else iters
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            times[c].append((time.perf_counter() - t0) / n * 1e3)
    return {c: statistics.median(v) for c, v in times.items()}


def measure_step(kind: str, variant: str = "default", repeats: int = 5, iters: int = 20,
                 **sizes) -> float:
    """Median ms per optimiser step of one model (see :func:`measure_steps`)."""
    return measure_steps([(kind, variant)], repeats, iters, **sizes)[(kind, variant)]


def measure_epoch(kind: str, batch: int = 40, steps: int = 50, dofs: int = 45, latent: int = 16,
                  hidden: int = 64, repeats: int = 3, epochs: int = 6,
                  n_seq: int = EPOCH_SEQS) -> float:
    """Median ms per epoch of the real ``train_*`` loop on ``n_seq`` sequences (no validation).

    Timed as (t(epochs) - t(1)) / (epochs - 1) to drop the set-up cost.
    """
    rng = np.random.default_rng(1)
    x = rng.standard_normal((n_seq, steps, dofs)).astype(np.float32)
    data = SequenceSet(x, np.ones(x.shape[:2], bool), rng.integers(0, N_CLASSES, x.shape[:2]))
    params = NetParams(latent_dim=latent, hidden=hidden)

    def run(n):
        cfg = TrainConfig(epochs=n, batch_size=batch, seed=0)
        t0 = time.perf_counter()
        if kind == "classifier":
            train_classifier(data, None, params, cfg, N_CLASSES)
        else:
            train_rwae(data, None, params, cfg, N_CLASSES if kind == "mtl_rwae" else 0)
        return time.perf_counter() - t0

    run(1)
    times = [(run(epochs) - run(1)) / (epochs - 1) * 1e3 for _ in range(repeats)]
    return statistics.median(times)


def measure_val(kind: str, n_seq: int = VAL_SEQS, steps: int = 50, dofs: int = 45,
                latent: int = 16, hidden: int = 64, repeats: int = 3) -> float:
    """Median ms of one validation pass (``evaluate_*``) over ``n_seq`` sequences."""
    rng = np.random.default_rng(2)
    x = rng.standard_normal((n_seq, steps, dofs)).astype(np.float32)
    data = SequenceSet(x, np.ones(x.shape[:2], bool), rng.integers(0, N_CLASSES, x.shape[:2]))
    torch.manual_seed(0)
    if kind == "classifier":
        net = Classifier(dofs, N_CLASSES, hidden, 0.1)
        run = lambda: evaluate_classifier(net, data)  # noqa: E731
    else:
        net = RWAE(dofs, latent, hidden, N_CLASSES if kind == "mtl_rwae" else 0, 0.1)
        run = lambda: evaluate_rwae(net, data)  # noqa: E731
    run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def protocol_hours(ms_epoch: dict[str, float], ms_val: dict[str, float] | None = None) -> float:
    """Wall hours of the thesis protocol on one thread, sequentially.

    Per segmentation (3): MTL cell = MTL RWAE; RWAE + CL cell = RWAE + classifier;
    CL cell = classifier; each cell trains 16 models for 750 epochs, the 15
    fold models with a validation pass per epoch (``ms_val``), the refit without.
    """
    ms_val = ms_val or dict.fromkeys(ms_epoch, 0.0)
    per_model = {k: MODELS_PER_CELL * ms_epoch[k] + (MODELS_PER_CELL - 1) * ms_val[k]
                 for k in ms_epoch}
    per_seg = per_model["mtl_rwae"] + per_model["rwae"] + 2 * per_model["classifier"]
    return 3 * per_seg * EPOCHS / 3.6e6


def _write_csv(path: Path, rows: list[dict], fields: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m regen_bench.bench train", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="sweeps/bench/", help="output folder for the CSV")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=40)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--dofs", type=int, default=45)
    ap.add_argument("--latent", type=int, default=16)
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--members", type=int, default=15,
                    help="members of the batched rows (5 trials x 3 folds = 15)")
    ap.add_argument("--epoch-seqs", type=int, default=EPOCH_SEQS,
                    help="sequences per epoch for ms_per_epoch")
    ap.add_argument("--ablation", action="store_true",
                    help="also time the slower RWAE variants (what each optimisation buys)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    torch.set_num_threads(args.threads)
    sizes = dict(batch=args.batch, steps=args.steps, dofs=args.dofs, latent=args.latent,
                 hidden=args.hidden)
    rows = []
    kinds = ("rwae", "mtl_rwae", "classifier")
    cases = [(k, v) for k in kinds for v in ("default", f"members={args.members}")]
    step_ms = measure_steps(cases, args.repeats, **sizes)
    for kind in kinds:
        ms_step = step_ms[(kind, "default")]
        ms_epoch = measure_epoch(kind, **sizes, repeats=max(1, args.repeats // 2),
                                 n_seq=args.epoch_seqs)
        base = {"model": kind, "batch": args.batch, "steps": args.steps, "dofs": args.dofs,
                "latent": args.latent if kind != "classifier" else 0}
        rows.append({**base, "members": 1, "ms_per_step": round(ms_step, 3),
                     "ms_per_member_step": round(ms_step, 3), "ms_per_epoch": round(ms_epoch, 2)})
        ms_m = step_ms[(kind, f"members={args.members}")]
        rows.append({**base, "members": args.members, "ms_per_step": round(ms_m, 3),
                     "ms_per_member_step": round(ms_m / args.members, 3), "ms_per_epoch": None})
        log.info("%-10s %8.3f ms/step %9.2f ms/epoch; %d members: %8.3f ms/step (%.2fx one)",
                 kind, ms_step, ms_epoch, args.members, ms_m, ms_m / ms_step)
    val_rows = []
    for kind in ("rwae", "mtl_rwae", "classifier"):
        ms = measure_val(kind, VAL_SEQS, args.steps, args.dofs, args.latent, args.hidden,
                         repeats=max(1, args.repeats // 2))
        val_rows.append({"model": kind, "sequences": VAL_SEQS, "ms_per_val": round(ms, 2)})
        log.info("%-10s %8.2f ms per validation pass (%d sequences)", kind, ms, VAL_SEQS)
    hours = protocol_hours({r["model"]: r["ms_per_epoch"] for r in rows if r["members"] == 1},
                           {r["model"]: r["ms_per_val"] for r in val_rows})
    log.info("thesis protocol (9 cells x 16 models x 750 epochs x %d seqs + validation), "
             "1 thread, sequential: %.2f h", args.epoch_seqs, hours)
    out = Path(args.out)
    _write_csv(out / "train.csv", rows, FIELDS)
    _write_csv(out / "train_val.csv", val_rows, ["model", "sequences", "ms_per_val"])
    result = {"train": rows, "val": val_rows, "protocol_hours_1thread": round(hours, 3)}
    if args.ablation:
        abl = []
        cases = [(k, v) for k in ("rwae", "mtl_rwae") for v in VARIANTS]
        for (kind, variant), ms in measure_steps(cases, args.repeats, **sizes).items():
            abl.append({"model": kind, "variant": variant, "ms_per_step": round(ms, 3)})
            log.info("%-10s %-13s %8.3f ms/step  (%s)", kind, variant, ms, VARIANT_HELP[variant])
        _write_csv(out / "train_ablation.csv", abl, ["model", "variant", "ms_per_step"])
        result["ablation"] = abl
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
