"""``prepare_dataset``: everything the benchmark needs at the target rate.

Order (thesis 4.1, 4.2.1, 3.2.1): (the frame is applied at load,
``data.frames``) select DOFs -> source-rate segments
(annotations or label file) -> resample to ``target_fps`` (segments mapped
by time) -> train/test split (the dataset's own, else stratified and grouped; or outer fold
``k`` of K, :func:`outer_split`)
-> per-agent standard scores fitted on the training recordings only ->
ZCV segments when needed (on the positions, or the normalised data for
``all_dofs``) -> per-frame targets and
class weights for the setting -> stratified k folds of the training part.
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import DataError
from .preprocess import Normalizer, pad_sequences, resample_dataset, select_dofs, split_train_test, stratified_kfold
from .types import InteractionDataset, Segment

__all__ = ["SETTINGS", "SEGMENT_SOURCES", "ZCV_METHODS", "PreparedData", "prepare_dataset", "zcv_segments",
           "outer_split"]

logger = logging.getLogger(__name__)

SETTINGS = ("seg", "segw", "noseg")
SEGMENT_SOURCES = ("auto", "annotations", "zcv")
# ZCV methods: "motion" (default: per-agent speed of the fastest joints, relative band with hysteresis,
# structure repair; segmentation/motion.py) or "all_dofs" (the thesis's literal rule: every z-scored DOF
# below zcv_threshold at once).
ZCV_METHODS = ("motion", "all_dofs")


@dataclass(frozen=True)
class PreparedData:
    """A dataset ready for training, everything at ``fps`` (the target rate).

    observed, controlled: per recording ``(T_i, D_o)``, ``(T_i, D_c)``,
    z-scored with ``norm_observed`` / ``norm_controlled`` (training statistics).
    raw_observed, raw_controlled: the same frames before normalisation.
    targets: per recording ``(T_i,)`` int64 class of each frame in the
    setting's class space (``class_names``; NoSeg: interactions, Seg/SegW:
    segments); class_cyclic ``(K,)`` bools; class_weights ``(K,)`` (SegW:
    inverse training-frame frequency, mean over present classes 1, absent 0;
    Seg/NoSeg: ones). segments: per recording, contiguous ``Segment``s in the
    class space (NoSeg: one covering the recording). interaction ``(R,)``.
    train_idx, test_idx: recording indices; folds: ``(fit_idx, val_idx)``
    pairs drawn from ``train_idx``. segmentation: the quality summary of the
    segments (``segmentation.quality.segmentation_quality``; None for NoSeg).
    """

    observed: tuple
    controlled: tuple
    raw_observed: tuple
    raw_controlled: tuple
    targets: tuple
    class_names: tuple
    class_cyclic: tuple
    class_weights: np.ndarray
    segments: tuple
    interaction: np.ndarray
    interaction_names: tuple
    train_idx: np.ndarray
    test_idx: np.ndarray
    folds: tuple
    norm_observed: Normalizer
    norm_controlled: Normalizer
    fps: float
    setting: str
    dof_names_observed: tuple
    dof_names_controlled: tuple
    fingerprint: str
    segment_source: str = ""
    recording_names: tuple = ()
    segmentation: dict | None = None
    controlled_unit: str = "m"      # raw controlled DOFs: "m" positions, "rad" joint angles

    @property
    def n_recordings(self) -> int:
        return len(self.observed)

    @property
    def n_classes(self) -> int:
        return len(self.class_names)

    def segments_digest(self) -> str | None:
        """Hash of the segments where they come from ZCV or a label file (None otherwise): a cache
        key part for stages that read the segments but not the setting's fingerprint."""
        if self.segment_source not in ("zcv", "label_file"):
            return None
        h = hashlib.sha256(repr(self.class_names).encode())
        for segs in self.segments:
            h.update(repr([(s.start, s.stop, s.label, s.missing) for s in segs]).encode())
        return h.hexdigest()[:16]

    def subset_arrays(self, idx, raw: bool = False) -> tuple[list, list, list]:
        """Observed, controlled and target arrays of the recordings ``idx`` (lists, copies)."""
        obs = self.raw_observed if raw else self.observed
        ctl = self.raw_controlled if raw else self.controlled
        idx = [int(i) for i in np.asarray(idx).ravel()]
        return [obs[i].copy() for i in idx], [ctl[i].copy() for i in idx], [self.targets[i].copy() for i in idx]

    def padded(self, idx, pad_target: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Padded batch of recordings ``idx``: observed ``(n, T_max, D_o)``, controlled
        ``(n, T_max, D_c)``, targets ``(n, T_max)`` (``pad_target`` on padding), mask ``(n, T_max)``."""
        obs, ctl, tgt = self.subset_arrays(idx)
        bo, mask = pad_sequences(obs)
        bc, _ = pad_sequences(ctl)
        bt, _ = pad_sequences(tgt, pad_value=pad_target)
        return bo, bc, bt, mask


def _fingerprint(ds: InteractionDataset, args: dict, label_file) -> str:
    h = hashlib.sha256(ds.fingerprint().encode())
    h.update(json.dumps(args, sort_keys=True, default=str).encode())
    if label_file is not None:
        h.update(Path(label_file).read_bytes())
    return h.hexdigest()[:16]


def outer_split(labels, groups, n_folds: int, seed: int, source: str = "data") -> tuple:
    """The K outer folds of all recordings: ``((train_idx, test_idx), ...)``, every recording in
    exactly one test part. Whole subject pairs per fold, stratified by class
    (``StratifiedGroupKFold``) where every recording has a group and there are at least K of
    them; stratified by class otherwise (e.g. NuiSI). labels, groups: ``(R,)`` (groups or None);
    the shuffle is seeded from ``seed`` (a stream of its own: the inner folds' are unchanged)."""
    labels = np.asarray(labels)
    if n_folds > labels.shape[0]:
        raise ValueError(f"evaluation.outer_folds: {n_folds} folds need at least as many recordings, "
                         f"got {labels.shape[0]}")
    if groups is not None and np.unique(groups).size < n_folds:
        logger.warning("%s: %d subject pairs, fewer than %d outer folds: outer folds not grouped",
                       source, np.unique(groups).size, n_folds)
        groups = None
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])
    folds = stratified_kfold(labels, np.arange(labels.shape[0]), n_folds, rng, groups=groups)
    return tuple((fit, test) for fit, test in folds)


def _check_args(setting, segment_source, label_file, target_fps, n_folds, zcv_threshold, zcv_method) -> float:
    """Validate ``prepare_dataset``'s options; returns the all-DOF ZCV threshold."""
    from regen_bench.segmentation import DEFAULT_ZCV_THRESHOLD

    if setting not in SETTINGS:
        raise ValueError(f"setting: expected one of {SETTINGS}, got {setting!r}")
    if segment_source not in SEGMENT_SOURCES:
        raise ValueError(f"segment_source: expected one of {SEGMENT_SOURCES}, got {segment_source!r}")
    if zcv_method not in ZCV_METHODS:
        raise ValueError(f"zcv_method: expected one of {ZCV_METHODS}, got {zcv_method!r}")
    if segment_source == "zcv" and label_file is not None:
        raise ValueError("label_file: given together with segment_source='zcv'; use 'auto' or 'annotations'")
    if not (isinstance(target_fps, (int, float)) and target_fps > 0):
        raise ValueError(f"target_fps: expected a positive number, got {target_fps!r}")
    if int(n_folds) != n_folds or n_folds < 0 or n_folds == 1:
        raise ValueError(f"n_folds: expected 0 or an integer >= 2, got {n_folds!r}")
    threshold = DEFAULT_ZCV_THRESHOLD if zcv_threshold is None else float(zcv_threshold)
    if not threshold > 0:
        raise ValueError(f"zcv_threshold: expected a positive number, got {zcv_threshold!r}")
    return threshold


def _source_segments(work: InteractionDataset, setting: str, segment_source: str, label_file):
    """Where the segments come from: ``(dataset, segment_names, segment_cyclic, source_used)``;
    source_used is ``"none"`` (NoSeg), ``"label_file"``, ``"annotations"`` or ``"zcv"``."""
    from regen_bench.segmentation import read_label_file

    from .vocabulary import segment_vocabulary

    seg_names, seg_cyclic = tuple(work.segment_names), tuple(work.segment_cyclic)
    if setting == "noseg":
        return work, seg_names, seg_cyclic, "none"
    if label_file is not None:
        try:
            per_rec, seg_names, seg_cyclic = read_label_file(
                label_file, [r.name for r in work.recordings], [r.n_steps for r in work.recordings],
                work.segment_names or None)
        except DataError as e:  # name the option that points at the file
            raise DataError(f"segmentation.label_file: {e}") from None
        empty = [work.recordings[i].name for i, s in enumerate(per_rec) if not s]
        if empty:
            raise DataError(f"{label_file}: no segments for recording(s) {empty[:5]} (segmentation.label_file)")
        work = work.with_recordings(replace(r, segments=s) for r, s in zip(work.recordings, per_rec))
        return work, seg_names, seg_cyclic, "label_file"
    if segment_source != "zcv" and work.recordings and all(r.segments for r in work.recordings):
        return work, seg_names, seg_cyclic, "annotations"
    if segment_source == "annotations":
        raise ValueError(f"segment_source='annotations': dataset {work.source!r} has no segment "
                         "annotations on every recording and no label_file was given")
    seg_names, seg_cyclic = segment_vocabulary(work.label_names)
    return work, seg_names, seg_cyclic, "zcv"


def zcv_segments(observed, controlled, interaction: str, seg_names, seg_cyclic, method: str = "motion",
                 threshold: float | None = None, normalised=None):
    """Labelled ZCV segments of one recording: ``(segments, detail)``.

    observed ``(T, D_o)``, controlled ``(T, D_c)`` at the target rate
    (positions for ``motion``); normalised: the z-scored ``(T, D_o + D_c)``
    frames (``all_dofs`` only). detail: the ``MotionSegmentation`` (motion) or
    the boundaries ``(n_b,)`` (all_dofs).
    """
    from regen_bench.segmentation import (DEFAULT_ZCV_THRESHOLD, find_zcv_boundaries, label_by_structure,
                                          segment_by_motion, split_at_boundaries)

    n = int(np.asarray(observed).shape[0])
    if method == "motion":
        detail = segment_by_motion(observed, controlled)
        boundaries = detail.boundaries
    else:
        thr = DEFAULT_ZCV_THRESHOLD if threshold is None else threshold
        boundaries = detail = find_zcv_boundaries(normalised, thr)
    return label_by_structure(split_at_boundaries(n, boundaries), interaction, seg_names, seg_cyclic), detail


def _segments(recs, obs, ctl, setting, source_used, label_names, seg_names, seg_cyclic, zcv_method, threshold):
    """Per-recording segments in the setting's class space, the class names and cyclic flags."""
    if setting == "noseg":
        segments = tuple((Segment(0, r.n_steps, r.label),) for r in recs)
        return segments, tuple(label_names), tuple(False for _ in label_names)
    if source_used == "zcv":
        segments = tuple(zcv_segments(r.observed, r.controlled, label_names[r.label], seg_names, seg_cyclic,
                                      zcv_method, threshold, np.concatenate([o, c], axis=1))[0]
                         for r, o, c in zip(recs, obs, ctl))
    else:
        segments = tuple(r.segments for r in recs)
    return segments, tuple(seg_names), tuple(bool(c) for c in seg_cyclic)


def prepare_dataset(ds: InteractionDataset, setting: str = "seg", target_fps: float = 5.0,
                    test_fraction: float = 0.2, n_folds: int = 3, seed: int = 0,
                    zcv_threshold: float | None = None, segment_source: str = "auto", label_file=None,
                    observed_dofs=None, controlled_dofs=None, zcv_method: str = "motion",
                    outer_folds: int = 1, outer_fold: int = 0) -> PreparedData:
    """Resample, split, normalise, segment and label a dataset for one setting.

    setting: ``"seg"``, ``"segw"`` or ``"noseg"``. target_fps: output rate.
    test_fraction, seed: the split when the dataset has none (stratified by
    interaction, grouped by ``Recording.group`` where every recording has one);
    n_folds: stratified folds of the training part (0: none).
    segment_source: ``"auto"`` (label file if given, else annotations if every
    recording has them, else ZCV + structure rule), ``"annotations"`` (label
    file or annotations, error if neither) or ``"zcv"``. label_file: CSV of
    segments at the source rate. zcv_method: ``ZCV_METHODS``; zcv_threshold:
    the ``all_dofs`` threshold in normalised units per target-rate step
    (default ``DEFAULT_ZCV_THRESHOLD``).
    observed_dofs, controlled_dofs: DOF names or indices to keep (None: all).
    outer_folds, outer_fold: 1 (default) is the single split above; K > 1 splits ALL recordings
    into K outer folds (:func:`outer_split`; a dataset's own train/test split is not used) and
    tests on fold ``outer_fold`` (0 <= outer_fold < K), the inner folds drawn from the rest.
    """
    from regen_bench.segmentation import class_weights, frame_targets, segmentation_quality

    threshold = _check_args(setting, segment_source, label_file, target_fps, n_folds, zcv_threshold, zcv_method)
    args = dict(setting=setting, target_fps=float(target_fps), test_fraction=float(test_fraction),
                n_folds=int(n_folds), seed=int(seed), zcv_threshold=threshold, segment_source=segment_source,
                observed_dofs=observed_dofs, controlled_dofs=controlled_dofs)
    work = select_dofs(ds, observed_dofs, controlled_dofs)
    work, seg_names, seg_cyclic, source_used = _source_segments(work, setting, segment_source, label_file)
    if source_used == "zcv":  # annotation runs keep the fingerprints they had before the option existed
        args["zcv_method"] = zcv_method
    src_fps = work.fps
    work = resample_dataset(work, float(target_fps))
    recs = work.recordings
    short = [r.name for r in recs if r.n_steps < 2]
    if short:
        raise DataError(f"{ds.source}: recording(s) {short[:5]} shorter than 2 frames at {target_fps} Hz")
    labels = np.array([r.label for r in recs], dtype=np.int64)
    splits, groups = [r.split for r in recs], [r.group for r in recs]
    rng_split, rng_folds = (np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(2))
    group_ids = np.array(groups) if all(g is not None for g in groups) else None
    if int(outer_folds) > 1:
        args.update(outer_folds=int(outer_folds), outer_fold=int(outer_fold))  # default fingerprints unchanged
        train_idx, test_idx = outer_split(labels, group_ids, int(outer_folds), int(seed), ds.source)[int(outer_fold)]
    else:
        train_idx, test_idx = split_train_test(
            labels, test_fraction, rng_split, groups=group_ids,
            split=splits if all(s is not None for s in splits) else None)
    # CV folds grouped by subject pair like the test split (where the data name enough pairs)
    if group_ids is not None and n_folds and np.unique(group_ids[train_idx]).size < int(n_folds):
        logger.warning("%s: %d subject pairs in the training split, fewer than %d folds: folds not grouped",
                       ds.source, np.unique(group_ids[train_idx]).size, int(n_folds))
        group_ids = None
    folds = stratified_kfold(labels, train_idx, int(n_folds), rng_folds, groups=group_ids) if n_folds else ()

    norm_o = Normalizer.fit([recs[i].observed for i in train_idx])
    norm_c = Normalizer.fit([recs[i].controlled for i in train_idx])
    obs = tuple(norm_o.transform(r.observed) for r in recs)
    ctl = tuple(norm_c.transform(r.controlled) for r in recs)
    segments, class_names, class_cyclic = _segments(recs, obs, ctl, setting, source_used, work.label_names,
                                                    seg_names, seg_cyclic, zcv_method, threshold)
    targets = tuple(frame_targets(s, r.n_steps) for s, r in zip(segments, recs))
    weights = (class_weights([targets[i] for i in train_idx], len(class_names)) if setting == "segw"
               else np.ones(len(class_names)))
    quality = None if setting == "noseg" else segmentation_quality(
        segments, labels, class_names, work.label_names, [r.name for r in recs], source_used,
        zcv_method if source_used == "zcv" else source_used)
    names = work.dof_names or tuple(f"dof_{i}" for i in range(work.observed_dims + work.controlled_dims))
    d_o = work.observed_dims
    logger.info("prepared %s: %d recordings at %.3g Hz (from %.3g Hz), setting %s, segments from %s",
                ds.source, len(recs), target_fps, src_fps, setting, source_used)
    return PreparedData(
        observed=obs, controlled=ctl,
        raw_observed=tuple(r.observed for r in recs), raw_controlled=tuple(r.controlled for r in recs),
        targets=targets, class_names=tuple(class_names), class_cyclic=class_cyclic, class_weights=weights,
        segments=segments, interaction=labels, interaction_names=tuple(work.label_names),
        train_idx=train_idx, test_idx=test_idx, folds=folds, norm_observed=norm_o, norm_controlled=norm_c,
        fps=float(target_fps), setting=setting, dof_names_observed=tuple(names[:d_o]),
        dof_names_controlled=tuple(names[d_o:]), fingerprint=_fingerprint(ds, args, label_file),
        segment_source=source_used, recording_names=tuple(r.name for r in recs), segmentation=quality,
        controlled_unit=str(work.meta.get("controlled_unit", "m")),
    )
