"""The dataset type every loader returns.

A recording holds two agents' joint trajectories over time: the observed
(leading, human) agent first and the controlled (following, robot) agent
second, each as an array ``(n_steps, n_dofs)`` at the dataset's frame rate.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["Segment", "Recording", "InteractionDataset", "MISSING_FIRST", "MISSING_LAST"]

MISSING_FIRST = "first"
MISSING_LAST = "last"


@dataclass(frozen=True)
class Segment:
    """One labelled segment ``[start, stop)`` (frames) of a recording.

    ``label`` indexes ``InteractionDataset.segment_names``. For incomplete
    cyclic segments ``missing`` says which half cycle is absent
    (``"first"``: the first frame is at phase 0.5; ``"last"``: the last frame
    is at phase 0.5); ``None`` for complete segments.
    """

    start: int
    stop: int
    label: int
    complete: bool = True
    missing: str | None = None

    @property
    def n_steps(self) -> int:
        return self.stop - self.start

    def phase_span(self) -> tuple[float, float]:
        """Phase of the first and last frame (thesis 4.2.2): (0, 1) when complete."""
        if self.missing == MISSING_FIRST:
            return 0.5, 1.0
        if self.missing == MISSING_LAST:
            return 0.0, 0.5
        return 0.0, 1.0


@dataclass(frozen=True)
class Recording:
    """One interaction instance.

    observed: ``(n_steps, n_observed_dofs)`` float64, the leading agent.
    controlled: ``(n_steps, n_controlled_dofs)`` float64, the following agent.
    label: interaction class, indexes ``InteractionDataset.label_names``.
    segments: annotated segments in time order (may be empty).
    group: subject/pair id for grouped splits, or None.
    split: ``"train"``/``"test"`` where the dataset defines its own split.
    """

    observed: np.ndarray
    controlled: np.ndarray
    label: int
    segments: tuple[Segment, ...] = ()
    group: int | None = None
    split: str | None = None
    name: str = ""

    @property
    def n_steps(self) -> int:
        return int(self.observed.shape[0])

    def frames(self) -> np.ndarray:
        """Both agents side by side: ``(n_steps, n_observed + n_controlled)``."""
        return np.concatenate([self.observed, self.controlled], axis=1)


@dataclass(frozen=True)
class InteractionDataset:
    """A set of two-agent recordings sharing DOF layout and frame rate."""

    recordings: tuple[Recording, ...]
    label_names: tuple[str, ...]
    fps: float
    segment_names: tuple[str, ...] = ()
    segment_cyclic: tuple[bool, ...] = ()
    dof_names: tuple[str, ...] | None = None
    source: str = ""
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def observed_dims(self) -> int:
        return int(self.recordings[0].observed.shape[1])

    @property
    def controlled_dims(self) -> int:
        return int(self.recordings[0].controlled.shape[1])

    @property
    def n_frames(self) -> int:
        return int(sum(r.n_steps for r in self.recordings))

    @property
    def has_segments(self) -> bool:
        return any(r.segments for r in self.recordings)

    def with_recordings(self, recordings) -> "InteractionDataset":
        return replace(self, recordings=tuple(recordings))

    def fingerprint(self) -> str:
        """SHA-256 over the frames, labels, segments and names (hex, 16 chars)."""
        h = hashlib.sha256()
        h.update(repr((self.label_names, float(self.fps), self.segment_names,
                       self.segment_cyclic, self.dof_names)).encode())
        for r in self.recordings:
            h.update(np.ascontiguousarray(r.observed, dtype=np.float64).tobytes())
            h.update(np.ascontiguousarray(r.controlled, dtype=np.float64).tobytes())
            h.update(repr((r.label, r.segments, r.group, r.split)).encode())
        return h.hexdigest()[:16]
