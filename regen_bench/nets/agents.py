"""Agent-specific input and output layers around the RWAE's shared recurrent core.

The thesis's RWAE encodes both agents' frames with one encoder (thesis 3.2.2;
5.2 names "distinguish the two agents" as the missing piece). With
``agent_dofs = (D_0, D_1)`` (agent 0 = the observed agent, agent 1 = the
controlled agent) the x_t half of the encoder's first layer and the
decoder's last layer exist once per agent, ``W_x^(a): (H, D_a)`` and
``W_out^(a): (D_a, H)``; the recurrence, prior, head and MMD stay shared.
Frames of both agents travel in one batch padded to ``D_max = max(D_a)``
with an agent id per sequence. Each agent's layer reads only its own
``D_a`` columns and the reconstruction error runs over the agent's own DOFs
only (``torch.where``, never ``0 * value``), so padded DOFs have no
influence and receive no gradient.

``model.agent_layers`` (the config option) picks when: ``auto`` (default)
exactly when the agents' DOF counts differ, ``always`` also with equal DOFs,
``never`` the thesis's shared layers (an error when the DOFs differ). The
name ``never`` instead of ``off``: YAML 1.1 reads ``off`` as false.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["OBSERVED", "CONTROLLED", "AGENT_LAYER_MODES", "resolve_agent_dofs", "select_by_agent",
           "pad_dofs", "compute_agent_recon_per_frame", "check_agent_ids", "check_agent_set",
           "compute_agent_recon_mse"]

#: agent ids of the two-agent pipeline
OBSERVED, CONTROLLED = 0, 1
AGENT_LAYER_MODES = ("auto", "always", "never")


def resolve_agent_dofs(mode: str, n_observed: int, n_controlled: int,
                       where: str = "model.agent_layers") -> tuple[int, int] | None:
    """``model.agent_layers`` on data with ``n_observed`` / ``n_controlled`` DOFs.

    Returns ``(D_o, D_c)`` for agent-specific layers, or None for the shared
    layers (``never``; ``auto`` with equal DOFs). ValueError naming ``where``
    for an unknown mode or ``never`` with unequal DOFs.
    """
    if mode not in AGENT_LAYER_MODES:
        raise ValueError(f"{where}: expected one of {', '.join(AGENT_LAYER_MODES)}, got {mode!r}")
    if mode == "never":
        if n_observed != n_controlled:
            raise ValueError(f"{where}=never: the shared RWAE encoder needs the same number of DOFs for "
                             f"both agents, got {n_observed} observed and {n_controlled} controlled "
                             f"(use {where}=auto or always, or model=cl)")
        return None
    if mode == "auto" and n_observed == n_controlled:
        return None
    return int(n_observed), int(n_controlled)


def check_agent_ids(agents, n_agents: int, n_seq: int) -> None:
    """ValueError unless ``agents`` is an ``(n_seq,)`` integer tensor with ids in ``0..n_agents-1``."""
    if agents is None:
        raise ValueError(f"this RWAE has agent-specific layers ({n_agents} agents): pass agents, "
                         f"an ({n_seq},) agent id per sequence (0 = observed, 1 = controlled)")
    if agents.shape[-1:] != (n_seq,) or agents.dtype not in (torch.int64, torch.int32):
        raise ValueError(f"agents must be an integer tensor ending in ({n_seq},); got "
                         f"{tuple(agents.shape)} {agents.dtype}")
    if agents.numel() and (int(agents.min()) < 0 or int(agents.max()) >= n_agents):
        raise ValueError(f"agent ids must be in 0..{n_agents - 1}; got {agents.unique().tolist()}")


def pad_dofs(x: torch.Tensor, width: int) -> torch.Tensor:
    """Zero-pad the last axis of ``x (..., D_a)`` to ``width``."""
    return x if x.shape[-1] == width else F.pad(x, (0, width - x.shape[-1]))


def select_by_agent(outs: Sequence[torch.Tensor], agents: torch.Tensor) -> torch.Tensor:
    """Each sequence's own agent's output.

    outs: per agent ``(T, *B, W)`` (B = ``(N,)``, or ``(M, N)`` for stacked
    members); agents: ``(*B,)`` integer ids. Returns ``(T, *B, W)``; the
    other agents' outputs get no gradient from it.
    """
    out = outs[0]
    for a in range(1, len(outs)):
        out = torch.where((agents == a).unsqueeze(-1), outs[a], out)
    return out


def compute_agent_recon_per_frame(x: torch.Tensor, x_hat: torch.Tensor, agents: torch.Tensor,
                                  agent_dofs: Sequence[int], reduction: str = "sum") -> torch.Tensor:
    """Squared reconstruction error per frame over each sequence's own agent's DOFs.

    x, x_hat: ``(T, *B, D_max)``; agents ``(*B,)``. ``sum``: eq. 2.1's
    ||x - y||^2 over the agent's D_a DOFs; ``mean``: that sum / D_a.
    Returns ``(T, *B)``; padded DOFs are excluded with ``torch.where``.
    """
    if reduction not in ("sum", "mean"):
        raise ValueError(f"reduction (model.recon) must be 'sum' or 'mean'; got {reduction!r}")
    counts = torch.as_tensor(list(agent_dofs), device=x.device)[agents]        # (*B,)
    own = torch.arange(x.shape[-1], device=x.device) < counts.unsqueeze(-1)    # (*B, D_max)
    diff = torch.where(own, x_hat - x, torch.zeros((), dtype=x.dtype, device=x.device))
    sq = (diff * diff).sum(-1)
    return sq if reduction == "sum" else sq / counts.to(x.dtype)


def check_agent_set(model_agent_dofs, data, name: str) -> None:
    """ValueError unless an agent-specific RWAE's set carries agent ids within its agents."""
    if model_agent_dofs is None or data is None:
        return
    if data.agents is None:
        raise ValueError(f"{name}: the RWAE has agent-specific layers (agent_dofs="
                         f"{list(model_agent_dofs)}) but the set has no agent ids (SequenceSet.agents)")
    if data.n_dofs != max(model_agent_dofs) or int(data.agents.max()) >= len(model_agent_dofs):
        raise ValueError(f"{name}: expected frames padded to {max(model_agent_dofs)} DOFs and agent ids "
                         f"< {len(model_agent_dofs)}; got {data.n_dofs} DOFs, ids {np.unique(data.agents).tolist()}")


def compute_agent_recon_mse(model, data) -> float:
    """Squared error per DOF and frame over each sequence's own agent's DOFs (agent models)."""
    sse, count = 0.0, 0.0
    for a, width in enumerate(model.agent_dofs):
        rows = np.flatnonzero(data.agents == a)
        if not len(rows):
            continue
        x = data.x[rows, :, :width]
        err = (model.reconstruct(x, agent=a) - x) ** 2
        sse += float(err[data.mask[rows]].sum())
        count += float(data.mask[rows].sum()) * width
    return sse / max(count, 1.0)
