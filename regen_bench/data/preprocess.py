"""Preprocessing cores (thesis 4.1, 4.2.1): resampling, DOF selection,
standard scores, padding, train-test and k-fold splits.

Pure functions on arrays and datasets; nothing here mutates its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np
from scipy.signal import firwin, resample_poly

from .types import InteractionDataset, Segment

__all__ = [
    "resample_trajectory",
    "resampled_length",
    "map_segments",
    "resample_dataset",
    "select_dofs",
    "Normalizer",
    "pad_sequences",
    "split_train_test",
    "stratified_kfold",
]

STD_FLOOR = 1e-8


def _ratio(source_fps: float, target_fps: float) -> Fraction:
    if not (source_fps > 0 and target_fps > 0):
        raise ValueError(f"fps: expected positive source and target rates, got {source_fps!r} -> {target_fps!r}")
    return Fraction(float(target_fps) / float(source_fps)).limit_denominator(1000)


def resampled_length(n_steps: int, source_fps: float, target_fps: float) -> int:
    """Frames after resampling ``n_steps`` frames: ``ceil(n_steps * up / down)``."""
    r = _ratio(source_fps, target_fps)
    return -(-int(n_steps) * r.numerator // r.denominator)


RESAMPLE_HALF_WIDTH = 3


def _lowpass(up: int, down: int, half_width: int) -> np.ndarray:
    rate = max(up, down)
    # Kaiser-windowed sinc, cutoff at the lower Nyquist rate; short support
    # (+-half_width output frames when downsampling) keeps the ringing of
    # fast movements out of the pauses next to them.
    return firwin(2 * half_width * rate + 1, 1.0 / rate, window=("kaiser", 5.0))


def resample_trajectory(trajectory: np.ndarray, source_fps: float, target_fps: float,
                        half_width: int = RESAMPLE_HALF_WIDTH) -> np.ndarray:
    """Anti-aliased polyphase resampling of ``(n_steps, n_dofs)`` to the target rate.

    Uses ``scipy.signal.resample_poly`` with the rational ratio
    ``target/source`` (denominator <= 1000), a Kaiser-windowed sinc low-pass of
    ``2 * half_width * max(up, down) + 1`` taps and linear-trend edge padding,
    so the ends do not ring towards zero. Frame ``k`` of the result lies at
    time ``k / target_fps``. Returns ``(resampled_length(n_steps, ...), n_dofs)``.
    """
    x = np.asarray(trajectory, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"trajectory: expected shape (n_steps, n_dofs), got {x.shape}")
    r = _ratio(source_fps, target_fps)
    if r == 1:
        return x.copy()
    if x.shape[0] < 2:
        raise ValueError(f"trajectory: need at least 2 frames to resample, got {x.shape[0]}")
    h = _lowpass(r.numerator, r.denominator, int(half_width))
    return resample_poly(x, r.numerator, r.denominator, axis=0, window=h, padtype="line")


def map_segments(segments, n_source: int, n_target: int, source_fps: float, target_fps: float) -> tuple[Segment, ...]:
    """Map segments to the target rate by time (rounded), keeping them non-empty and contiguous.

    segments: time-ordered ``Segment``s of a recording with ``n_source``
    frames; assumed contiguous (gaps are closed by extending the earlier
    segment). Returns segments covering ``range(n_target)``.
    """
    segs = sorted(segments, key=lambda s: s.start)
    if not segs:
        return ()
    if len(segs) > n_target:
        raise ValueError(f"segments: {len(segs)} segments do not fit into {n_target} frames at {target_fps} Hz")
    scale = float(target_fps) / float(source_fps)
    inner = [int(round(s.start * scale)) for s in segs[1:]]
    edges = [0, *inner, n_target]
    k = len(segs)
    for i in range(1, k):  # forward: strictly increasing
        edges[i] = max(edges[i], edges[i - 1] + 1)
    for i in range(k - 1, 0, -1):  # backward: leave room for the later ones
        edges[i] = min(edges[i], edges[i + 1] - 1)
    return tuple(replace(s, start=a, stop=b) for s, a, b in zip(segs, edges[:-1], edges[1:]))


def resample_dataset(ds: InteractionDataset, target_fps: float) -> InteractionDataset:
    """Every recording (both agents) and its segments at ``target_fps``."""
    if float(target_fps) == float(ds.fps):
        return ds
    recs = []
    for r in ds.recordings:
        obs = resample_trajectory(r.observed, ds.fps, target_fps)
        ctrl = resample_trajectory(r.controlled, ds.fps, target_fps)
        segs = map_segments(r.segments, r.n_steps, obs.shape[0], ds.fps, target_fps)
        recs.append(replace(r, observed=obs, controlled=ctrl, segments=segs))
    return replace(ds, recordings=tuple(recs), fps=float(target_fps))


def _dof_indices(spec, names, n: int, what: str) -> np.ndarray:
    if spec is None:
        return np.arange(n)
    idx = []
    for item in spec:
        if isinstance(item, str):
            if names is None or item not in names:
                raise ValueError(f"{what}: unknown DOF name {item!r}; known: {list(names or [])}")
            idx.append(list(names).index(item))
        else:
            i = int(item)
            if not 0 <= i < n:
                raise ValueError(f"{what}: DOF index {i} out of range [0, {n})")
            idx.append(i)
    if not idx:
        raise ValueError(f"{what}: selects no DOFs")
    return np.asarray(idx, dtype=np.int64)


def select_dofs(ds: InteractionDataset, observed=None, controlled=None) -> InteractionDataset:
    """Keep only some DOFs of each agent.

    observed, controlled: ``None`` (all) or a sequence of DOF names (from
    ``ds.dof_names``, per agent) or indices into that agent's DOFs.
    """
    if observed is None and controlled is None:
        return ds
    d_o = ds.observed_dims
    names = ds.dof_names
    n_obs = names[:d_o] if names else None
    n_ctl = names[d_o:] if names else None
    io = _dof_indices(observed, n_obs, d_o, "observed_dofs")
    ic = _dof_indices(controlled, n_ctl, ds.controlled_dims, "controlled_dofs")
    recs = tuple(replace(r, observed=r.observed[:, io], controlled=r.controlled[:, ic]) for r in ds.recordings)
    new_names = tuple(n_obs[i] for i in io) + tuple(n_ctl[i] for i in ic) if names else None
    return replace(ds, recordings=recs, dof_names=new_names)


@dataclass(frozen=True)
class Normalizer:
    """Per-DOF standard score ``(x - mean) / std`` (thesis 4.2.1).

    mean, std: ``(n_dofs,)``; ``std`` is floored at ``1e-8``.
    """

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, arrays) -> "Normalizer":
        """Statistics over all frames of a sequence of ``(T_i, n_dofs)`` arrays."""
        arrays = [np.asarray(a, dtype=np.float64) for a in arrays]
        if not arrays:
            raise ValueError("Normalizer.fit: needs at least one array")
        dims = {a.shape[1] if a.ndim == 2 else None for a in arrays}
        if len(dims) != 1 or None in dims:
            raise ValueError(f"Normalizer.fit: expected (T_i, n_dofs) arrays of equal n_dofs, got dims {dims}")
        x = np.concatenate(arrays, axis=0)
        if x.shape[0] == 0:
            raise ValueError("Normalizer.fit: the arrays hold no frames")
        return cls(mean=x.mean(axis=0), std=np.maximum(x.std(axis=0), STD_FLOOR))

    def _check(self, a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64)
        if a.shape[-1] != self.mean.shape[0]:
            raise ValueError(f"Normalizer: expected last dimension {self.mean.shape[0]}, got shape {a.shape}")
        return a

    def transform(self, a: np.ndarray) -> np.ndarray:
        """``(..., n_dofs)`` -> standard scores, same shape."""
        return (self._check(a) - self.mean) / self.std

    def inverse_transform(self, a: np.ndarray) -> np.ndarray:
        """Standard scores ``(..., n_dofs)`` -> original units, same shape."""
        return self._check(a) * self.std + self.mean

    def to_dict(self) -> dict:
        """JSON-ready ``{"mean": [...], "std": [...]}``."""
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Normalizer":
        mean = np.asarray(d["mean"], dtype=np.float64)
        std = np.asarray(d["std"], dtype=np.float64)
        if mean.shape != std.shape or mean.ndim != 1:
            raise ValueError(f"Normalizer.from_dict: mean {mean.shape} and std {std.shape} must be equal 1-D shapes")
        return cls(mean=mean, std=np.maximum(std, STD_FLOOR))


def pad_sequences(sequences, pad_value: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Pad variable-length sequences for batching (thesis 3.2.2, padding + mask).

    sequences: list of ``(T_i, n_dofs)`` (or ``(T_i,)``) arrays.
    Returns ``batch`` ``(n_seq, T_max, n_dofs)`` (or ``(n_seq, T_max)``),
    float64 for float input, the input's dtype otherwise, padded with
    ``pad_value``; and ``mask`` ``(n_seq, T_max)`` bool, True on real frames.
    """
    seqs = [np.asarray(s) for s in sequences]
    if not seqs:
        raise ValueError("pad_sequences: needs at least one sequence")
    tails = {s.shape[1:] for s in seqs}
    if len(tails) != 1 or seqs[0].ndim not in (1, 2):
        raise ValueError(f"pad_sequences: expected (T_i,) or (T_i, n_dofs) arrays of one width, got {tails}")
    dtype = np.result_type(*seqs)
    if np.issubdtype(dtype, np.floating):
        dtype = np.float64
    t_max = max(s.shape[0] for s in seqs)
    batch = np.full((len(seqs), t_max, *seqs[0].shape[1:]), pad_value, dtype=dtype)
    mask = np.zeros((len(seqs), t_max), dtype=bool)
    for i, s in enumerate(seqs):
        batch[i, : s.shape[0]] = s
        mask[i, : s.shape[0]] = True
    return batch, mask


def _stratified_group_test(labels, groups, test_fraction, rng):
    """Greedy choice of whole groups whose per-class counts best match the target."""
    classes = np.unique(labels)
    ugroups = rng.permutation(np.unique(groups))
    counts = {g: np.array([np.sum((groups == g) & (labels == c)) for c in classes]) for g in ugroups}
    target = test_fraction * np.array([np.sum(labels == c) for c in classes])
    chosen, current = [], np.zeros(len(classes))
    remaining = list(ugroups)
    while remaining:
        err_now = np.sum((current - target) ** 2)
        errs = [np.sum((current + counts[g] - target) ** 2) for g in remaining]
        j = int(np.argmin(errs))
        if errs[j] >= err_now:
            break
        current = current + counts[remaining[j]]
        chosen.append(remaining.pop(j))
    if not chosen:  # at least one group in the test split
        chosen.append(remaining.pop(0))
    if not remaining:
        raise ValueError("groups: too few groups to hold out a test split and keep training data")
    return np.isin(groups, chosen)


def split_train_test(labels, test_fraction: float = 0.2, rng: np.random.Generator | None = None,
                     groups=None, split=None) -> tuple[np.ndarray, np.ndarray]:
    """Train and test recording indices.

    labels: ``(R,)`` interaction labels. split: optional ``(R,)`` of
    ``"train"``/``"test"`` (the dataset's own split, used as is when given).
    Otherwise ``test_fraction`` of each class goes to the test split
    (stratified), choosing whole groups when ``groups`` ``(R,)`` is given.
    Returns sorted ``(train_idx, test_idx)`` int64 arrays.
    """
    labels = np.asarray(labels)
    n = labels.shape[0]
    if split is not None:
        split = np.asarray(split, dtype=object)
        bad = set(split.tolist()) - {"train", "test"}
        if bad:
            raise ValueError(f"split: expected 'train'/'test' per recording, found {sorted(map(str, bad))}")
        test = split == "test"
    else:
        if not 0.0 < test_fraction < 1.0:
            raise ValueError(f"test_fraction: expected a value in (0, 1), got {test_fraction!r}")
        rng = rng if rng is not None else np.random.default_rng(0)
        if groups is not None:
            test = _stratified_group_test(labels, np.asarray(groups), test_fraction, rng)
        else:
            test = np.zeros(n, dtype=bool)
            for c in np.unique(labels):
                idx = rng.permutation(np.flatnonzero(labels == c))
                k = int(round(test_fraction * idx.size))
                k = min(max(k, 1 if idx.size > 1 else 0), idx.size - 1)
                test[idx[:k]] = True
    train_idx, test_idx = np.flatnonzero(~test), np.flatnonzero(test)
    if train_idx.size == 0 or test_idx.size == 0:
        raise ValueError(f"split: got {train_idx.size} train and {test_idx.size} test recordings; both must be non-empty")
    return train_idx.astype(np.int64), test_idx.astype(np.int64)


def stratified_kfold(labels, indices, n_folds: int, rng: np.random.Generator | None = None,
                     groups=None) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Stratified k-fold splits of ``indices`` (recording indices, e.g. ``train_idx``).

    labels: ``(R,)`` labels of all recordings. groups: optional ``(R,)``
    subject-pair ids of all recordings: then whole groups go to one fold
    (``sklearn.model_selection.StratifiedGroupKFold``), like the test split, so
    the same people never sit in a fold's training and validation parts.
    Without groups, each class's recordings are shuffled and dealt round-robin
    into the folds. Returns ``n_folds`` pairs ``(fit_idx, val_idx)`` of sorted
    int64 arrays drawn from ``indices``.
    """
    labels = np.asarray(labels)
    indices = np.asarray(indices, dtype=np.int64)
    if int(n_folds) != n_folds or n_folds < 2:
        raise ValueError(f"n_folds: expected an integer >= 2, got {n_folds!r}")
    if indices.size < n_folds:
        raise ValueError(f"n_folds: {n_folds} folds need at least as many recordings, got {indices.size}")
    rng = rng if rng is not None else np.random.default_rng(0)
    if groups is not None:
        return _group_kfold(labels, indices, int(n_folds), rng, np.asarray(groups))
    fold_of = np.empty(indices.size, dtype=np.int64)
    offset = 0
    for c in np.unique(labels[indices]):
        pos = rng.permutation(np.flatnonzero(labels[indices] == c))
        fold_of[pos] = (np.arange(pos.size) + offset) % n_folds
        offset += pos.size  # continue dealing where the last class stopped: balanced fold sizes
    return tuple((np.sort(indices[fold_of != k]), np.sort(indices[fold_of == k])) for k in range(int(n_folds)))


def _group_kfold(labels, indices, n_folds: int, rng: np.random.Generator, groups: np.ndarray):
    """Stratified folds of whole groups (see :func:`stratified_kfold`)."""
    from sklearn.model_selection import StratifiedGroupKFold

    if groups.shape[0] != labels.shape[0]:
        raise ValueError(f"groups: expected one id per recording ({labels.shape[0]}), got {groups.shape[0]}")
    n_groups = np.unique(groups[indices]).size
    if n_groups < n_folds:
        raise ValueError(f"n_folds: {n_folds} grouped folds need at least as many subject pairs in the "
                         f"training split, got {n_groups}")
    cv = StratifiedGroupKFold(n_splits=n_folds, shuffle=True, random_state=int(rng.integers(2**31 - 1)))
    return tuple((np.sort(indices[fit]), np.sort(indices[val]))
                 for fit, val in cv.split(indices, labels[indices], groups[indices]))
