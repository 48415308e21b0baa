"""What the networks read of a frame: the pose, its displacement since the first frame, or both.

``model.input`` (a named variant; the thesis feeds the pose itself):

- ``absolute`` (default, thesis): ``x_t``;
- ``displacement``: ``x_t - x_0`` of each agent, ``x_0`` the recording's first
  frame. Causal: ``x_0`` is known at the first step, so the online step equals
  the batch path, and a constant offset of a recording (where a person stands,
  their posture) changes nothing;
- ``both``: ``[x_t, x_t - x_0]`` concatenated (twice the DOFs).

The transform sits in front of every network (RWAE encoder, MTL RWAE,
classifier) and the RWAE reconstructs what it reads: under ``displacement``
its decoder outputs the displacement ``x_t - x_0`` of the agent, and
:func:`restore_absolute` adds the agent's ``x_0`` back (the robot's own start
pose for the controlled agent); under ``both`` it outputs ``[x_t, x_t - x_0]``
and the absolute half is taken. BIP libraries on raw joints (CL only) never see
the transform. All arrays are z-scored joints (the offset is per DOF, so it
commutes with the per-DOF normalisation).
"""

from __future__ import annotations

import numpy as np

__all__ = ["INPUT_MODES", "check_input_mode", "input_width", "transform_input", "restore_absolute",
           "InputStream"]

INPUT_MODES = ("absolute", "displacement", "both")


def check_input_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`INPUT_MODES`; ValueError naming the key otherwise."""
    if mode not in INPUT_MODES:
        raise ValueError(f"model.input: expected one of {', '.join(INPUT_MODES)}, got {mode!r}")
    return mode


def input_width(n_dofs: int, mode: str) -> int:
    """DOFs the network reads for ``n_dofs`` DOFs of an agent."""
    return 2 * int(n_dofs) if check_input_mode(mode) == "both" else int(n_dofs)


def _apply(x: np.ndarray, x0: np.ndarray, mode: str) -> np.ndarray:
    if mode == "absolute":
        return x
    d = x - x0
    return d if mode == "displacement" else np.concatenate([x, d], axis=-1)


def transform_input(x: np.ndarray, mode: str) -> np.ndarray:
    """One recording ``(T, D)`` -> the network input ``(T, input_width(D, mode))`` (x_0 = ``x[0]``)."""
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] < 1:
        raise ValueError(f"transform_input: expected (n_steps >= 1, n_dofs), got shape {x.shape}")
    return _apply(x, x[:1], check_input_mode(mode))


def restore_absolute(y: np.ndarray, x0: np.ndarray, mode: str) -> np.ndarray:
    """Network-space frames ``(..., D')`` (e.g. an RWAE's decoding) -> absolute poses ``(..., D)``.

    x0: ``(D,)`` the agent's first frame (absolute; unused under ``absolute`` and ``both``).
    """
    y = np.asarray(y)
    mode = check_input_mode(mode)
    if mode == "absolute":
        return y
    if mode == "both":
        return y[..., : y.shape[-1] // 2]
    return y + np.asarray(x0, dtype=y.dtype)


class InputStream:
    """The online transform: remembers the first frame after :meth:`reset`."""

    def __init__(self, mode: str = "absolute"):
        self.mode = check_input_mode(mode)
        self.x0: np.ndarray | None = None

    def reset(self) -> None:
        self.x0 = None

    def step(self, x_t: np.ndarray) -> np.ndarray:
        """Frame ``(D,)`` -> network input ``(D',)``; the first call after ``reset`` sets x_0."""
        x_t = np.asarray(x_t)
        if self.x0 is None:
            self.x0 = x_t.copy()
        return _apply(x_t, self.x0, self.mode)
