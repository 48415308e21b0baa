"""Segmentation quality: does each recording follow its interaction's structure?

A recording is *valid* when its segment labels read initiation -> one or
more main segments of its own interaction -> return, in that order (thesis
4.1, Figure 4.1).
"""

from __future__ import annotations

import numpy as np

from regen_bench.data.vocabulary import interaction_structure

__all__ = ["is_valid_structure", "segmentation_quality"]


def is_valid_structure(labels, interaction: str) -> bool:
    """labels: segment class names of one recording in time order."""
    init, main, ret = interaction_structure(interaction)
    labels = list(labels)
    return (len(labels) >= 3 and labels[0] == init and labels[-1] == ret
            and all(lab == main for lab in labels[1:-1]))


def segmentation_quality(segments, interactions, class_names, interaction_names, recording_names,
                         source: str, method: str) -> dict:
    """Summary over recordings.

    segments: per recording, ``Segment``s labelled in ``class_names``;
    interactions: ``(R,)`` interaction index per recording into
    ``interaction_names``; recording_names: ``(R,)``. Returns
    ``{"source", "method", "recordings", "valid", "valid_share", "missing_main": [names],
    "segments_per_recording": {"median", "max"}}``.
    """
    valid, missing, counts = 0, [], []
    for segs, k, name in zip(segments, np.asarray(interactions).tolist(), recording_names):
        interaction = interaction_names[int(k)]
        labels = [class_names[s.label] for s in sorted(segs, key=lambda s: s.start)]
        valid += is_valid_structure(labels, interaction)
        if interaction_structure(interaction)[1] not in labels:
            missing.append(str(name))
        counts.append(len(labels))
    n = len(counts)
    return {
        "source": source, "method": method, "recordings": n, "valid": int(valid),
        "valid_share": round(valid / n, 4) if n else 0.0, "missing_main": missing,
        "segments_per_recording": {"median": float(np.median(counts)) if n else 0.0,
                                   "max": int(max(counts)) if n else 0},
    }
