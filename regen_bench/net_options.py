"""What a cell's configuration says about its networks (no Hydra, no torch at import).

Each reads one option of the cell's resolved config (``spec.extra["config"]``) with the
thesis default where it is absent: ``model.input``, ``model.cls_weight``,
``model.agent_layers``, ``tuning.batched``, ``tuning.refit_epochs``; and
:func:`sequences_for` builds the networks' per-recording inputs from the prepared data.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from regen_bench.stages import CellSpec

__all__ = ["sequences_for", "model_agent_dofs", "model_input", "cls_weight", "search_batched", "refit_mode",
           "network_source"]


def _option(spec: CellSpec, group: str, key: str, default):
    """``<group>.<key>`` of the cell's resolved config, or ``default`` where it is absent."""
    return ((spec.extra.get("config") or {}).get(group) or {}).get(key, default)


def sequences_for(prep, idx, both_agents: bool, input_mode: str = "absolute"):
    """Per-recording network inputs, targets and agent ids (0 observed, 1 controlled).

    both_agents: the shared encoder is trained on the observed AND the
    controlled agent's sequences (thesis 3.2.2), each with the per-frame targets.
    input_mode: ``model.input`` (:func:`regen_bench.nets.inputs.transform_input`, per agent and recording).
    Returns (list of ``(T_i, D_a')``, list of ``(T_i,)``, list of agent ids).
    """
    from regen_bench.nets.inputs import transform_input

    agents = (0, 1) if both_agents else (0,)  # per recording: observed, then controlled
    xs = [transform_input((prep.observed, prep.controlled)[a][i], input_mode) for i in idx for a in agents]
    return xs, [prep.targets[i] for i in idx for _ in agents], [a for _ in idx for a in agents]


def model_agent_dofs(spec: CellSpec, prep) -> tuple[int, int] | None:
    """``model.agent_layers`` on the prepared data: RWAE per-agent DOFs (D_o, D_c), or None (shared; CL)."""
    from regen_bench.nets.agents import resolve_agent_dofs
    from regen_bench.nets.inputs import input_width
    if spec.model_kind not in ("mtl_rwae", "rwae_cl"):
        return None
    mode = _option(spec, "model", "agent_layers", "auto")
    width = input_width(prep.observed[0].shape[1], model_input(spec)), input_width(prep.controlled[0].shape[1],
                                                                                   model_input(spec))
    return resolve_agent_dofs(str(mode), *width)


def model_input(spec: CellSpec) -> str:
    """``model.input`` (default ``absolute``, the thesis): what every network reads of a frame."""
    return str(_option(spec, "model", "input", "absolute"))


def cls_weight(spec: CellSpec, role: str) -> float:
    """``model.cls_weight`` of the MTL RWAE's CEL (default 1, eq. 3.2); 1 for every other role."""
    return float(_option(spec, "model", "cls_weight", 1.0)) if role == "mtl" else 1.0


def search_batched(spec: CellSpec) -> bool:
    """``tuning.batched`` (default true): train a search's fits as one batch of members.

    Not part of any stage key: batched and one-at-a-time fits equal each other
    within float rounding (tests/test_nets_batched.py), like runs on different
    thread counts, so either may fill or reuse the cache.
    """
    return bool(_option(spec, "tuning", "batched", True))


def refit_mode(spec: CellSpec) -> str:
    """``tuning.refit_epochs`` (default ``search``): :mod:`regen_bench.tuning.refit`."""
    return str(_option(spec, "tuning", "refit_epochs", "search"))


def network_source(spec: CellSpec) -> tuple[str, str]:
    """``networks`` (``train``, default | ``reference``) and ``paths.networks``, the committed networks
    (:mod:`regen_bench.reference_nets`)."""
    config = spec.extra.get("config") or {}
    return str(config.get("networks", "train")), str((config.get("paths") or {}).get("networks",
                                                                                  "results/reference-networks"))
