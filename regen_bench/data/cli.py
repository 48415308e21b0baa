"""``regen-data``: describe, convert and synthesise datasets.

::

    regen-data describe [data=<loader>] [data.<option>=<value> ...] [prep.<option>=<value> ...] [--preprocessed]
    regen-data convert  [data=<loader>] [data.<option>=<value> ...] --out FILE.npz
    regen-data synth    --out DIR [--format archive|buetepage] [--seed N] [--recordings N]
    regen-data segment  [data=<loader>] [data.<option>=<value> ...] [prep.<option>=<value> ...] --out labels.csv
                        [--figures DIR]

Overrides are Hydra-style ``key=value`` tokens parsed here (values through
``yaml.safe_load``): ``data=<name>`` picks the loader (default synthetic),
``data.<opt>`` are ``load_dataset`` keyword options, ``prep.<opt>`` are
``prepare_dataset`` keyword options (with ``--preprocessed``). Errors go to
stderr as one line; the exit status is non-zero.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections import Counter
from pathlib import Path

import yaml

from .archive import write_archive
from .buetepage import write_buetepage
from .loaders import LOADERS, load_dataset
from .prepare import prepare_dataset
from .synthetic import generate_synthetic

__all__ = ["main", "parse_overrides", "describe"]

logger = logging.getLogger(__name__)


def parse_overrides(tokens) -> tuple[str, dict, dict]:
    """``["data=nuisi", "data.allow_pickle=true", "prep.setting=noseg"]`` -> (loader, data opts, prep opts)."""
    loader, data_opts, prep_opts = "synthetic", {}, {}
    for tok in tokens:
        key, sep, raw = tok.partition("=")
        if not sep or not key:
            raise ValueError(f"override {tok!r}: expected key=value")
        key = key.lstrip("+")
        try:
            value = yaml.safe_load(raw) if raw != "" else None
        except yaml.YAMLError as e:
            raise ValueError(f"override {tok!r}: value is not valid YAML ({e.__class__.__name__})") from None
        if key == "data":
            if value not in LOADERS:
                raise ValueError(f"override {tok!r}: unknown loader; expected one of {sorted(LOADERS)}")
            loader = str(value)
        elif key.startswith("data.") and len(key) > 5:
            opt = key[5:]
            if opt in ("name", "loader", "target_fps"):  # keys of the conf/data YAML that are not loader options
                if opt == "target_fps":
                    prep_opts["target_fps"] = value
                continue
            data_opts[opt] = value
        elif key.startswith("prep.") and len(key) > 5:
            prep_opts[key[5:]] = value
        else:
            raise ValueError(f"override {tok!r}: expected data=<loader>, data.<option>=... or prep.<option>=...")
    return loader, data_opts, prep_opts


def describe(ds) -> dict:
    """Summary of a dataset (lengths in frames at its own rate)."""
    lengths = [r.n_steps for r in ds.recordings]
    labels = Counter(ds.label_names[r.label] for r in ds.recordings)
    segs = Counter(ds.segment_names[s.label] for r in ds.recordings for s in r.segments)
    return {
        "source": ds.source,
        "recordings": len(ds.recordings),
        "frames": int(sum(lengths)),
        "fps": float(ds.fps),
        "observed_dims": ds.observed_dims,
        "controlled_dims": ds.controlled_dims,
        "label_counts": {n: int(labels.get(n, 0)) for n in ds.label_names},
        "segment_counts": {n: int(segs.get(n, 0)) for n in ds.segment_names} if segs else {},
        "min_length": int(min(lengths)),
        "max_length": int(max(lengths)),
        "frame": ds.meta.get("frame", {"frame": "recorded"}),
    }


def _describe_prepared(prep) -> dict:
    lengths = [o.shape[0] for o in prep.observed]
    labels = Counter(prep.interaction_names[i] for i in prep.interaction.tolist())
    segs = Counter(prep.class_names[s.label] for segs in prep.segments for s in segs)
    return {
        "recordings": len(lengths),
        "frames": int(sum(lengths)),
        "fps": prep.fps,
        "observed_dims": int(prep.observed[0].shape[1]),
        "controlled_dims": int(prep.controlled[0].shape[1]),
        "label_counts": {n: int(labels.get(n, 0)) for n in prep.interaction_names},
        "segment_counts": ({n: int(segs.get(n, 0)) for n in prep.class_names} if prep.setting != "noseg" else {}),
        "min_length": int(min(lengths)),
        "max_length": int(max(lengths)),
        "setting": prep.setting,
        "segment_source": prep.segment_source,
        "train": int(prep.train_idx.size),
        "test": int(prep.test_idx.size),
        "class_weights": [round(float(w), 6) for w in prep.class_weights],
        "fingerprint": prep.fingerprint,
        "segmentation": prep.segmentation,
    }


def _segment(args) -> dict:
    """``regen-data segment``: ZCV (by default) segments of every recording for review."""
    from regen_bench.segmentation.review import write_review

    loader, data_opts, prep_opts = parse_overrides(args.overrides)
    ds = load_dataset(loader, **data_opts)
    prep_opts = {"setting": "seg", "segment_source": "zcv", "n_folds": 0, **prep_opts}
    lengths = [r.n_steps for r in ds.recordings]  # prepare_dataset keeps the recordings' order
    return write_review(prepare_dataset(ds, **prep_opts), lengths, ds.fps, args.out, args.figures)


def _build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="regen-data", description="Describe, convert and synthesise datasets.")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("describe", help="print a JSON summary of a dataset")
    d.add_argument("overrides", nargs="*", help="data=<loader> data.<option>=<value> prep.<option>=<value>")
    d.add_argument("--preprocessed", action="store_true", help="also summarise it after prepare_dataset")
    c = sub.add_parser("convert", help="write any supported source as an archive")
    c.add_argument("overrides", nargs="*")
    c.add_argument("--out", required=True, help="output .npz file")
    g = sub.add_parser("segment", help="ZCV segments as a label file (source rate) + one figure per recording")
    g.add_argument("overrides", nargs="*")
    g.add_argument("--out", required=True, help="output label file (.csv) for segmentation.label_file")
    g.add_argument("--figures", default=None, help="folder for one PNG per recording")
    s = sub.add_parser("synth", help="write the synthetic set")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--format", choices=("archive", "buetepage"), default="archive")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--recordings", type=int, default=192)
    return p


def main(argv=None) -> int:
    """Console entry point; returns the exit status."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse already printed its one-line usage error
        return int(e.code or 0)
    try:
        if args.command == "describe":
            loader, data_opts, prep_opts = parse_overrides(args.overrides)
            ds = load_dataset(loader, **data_opts)
            out = describe(ds)
            if args.preprocessed:
                out["preprocessed"] = _describe_prepared(prepare_dataset(ds, **prep_opts))
            print(json.dumps(out, indent=2))
        elif args.command == "convert":
            loader, data_opts, _ = parse_overrides(args.overrides)
            data_opts.setdefault("frame", "recorded")  # convert keeps the recordings as given unless asked
            ds = load_dataset(loader, **data_opts)
            path = write_archive(ds, Path(args.out))
            logger.info("wrote %s", path)
            print(json.dumps({"out": str(path), "recordings": len(ds.recordings)}))
        elif args.command == "segment":
            print(json.dumps(_segment(args)))
        else:
            ds = generate_synthetic(seed=args.seed, n_recordings=args.recordings)
            out_dir = Path(args.out)
            if args.format == "archive":
                path = write_archive(ds, out_dir / "synthetic.npz")
            else:
                path = write_buetepage(ds, out_dir)
            print(json.dumps({"out": str(path), "format": args.format, "recordings": len(ds.recordings)}))
    except (ValueError, OSError, TypeError) as e:
        msg = " ".join(str(e).split())
        print(f"regen-data: error: {msg}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
