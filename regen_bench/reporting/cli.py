"""``regen-report``: tables and figures from tidy results, no training code involved.

    regen-report [RESULTS_DIR ...] [--out DIR] [--no-animations] [--tables-only]
                 [--max-frames N] [-j JOBS] [--mlflow [URI]] [-v]

Reads every cell (a folder with ``status.json``) under the given results
folders (default ``results/``) and writes ``tables/``, ``figures/``,
``animations/``, ``index.md`` and ``index.html`` under ``--out`` (default
``sweeps/report/<results folder names>``, git-ignored). The committed
reference report is rebuilt only when asked: ``regen-report results/reference
--out report``. regen-report owns the folders it writes (a ``.regen-report``
marker): it removes their stale files and refuses a non-empty folder without
the marker. Exit status 2 with one line on stderr when the records cannot be
reported.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path
from typing import Sequence

import pandas as pd

from regen_bench.reporting.collect import ReportError, Results, config_label, load_results
from regen_bench.reporting.findings_table import findings_tables
from regen_bench.reporting.index import Artifact, write_index
from regen_bench.reporting.jobs import make_pool, render_examples, render_gif, submit_job
from regen_bench.reporting.mlflow_export import DEFAULT_TRACKING_URI, export_records
from regen_bench.reporting.outdir import OutDirError, claim_out_dir, default_out_dir, remove_stale_files
from regen_bench.reporting.provenance import revision_statement
from regen_bench.tracking.records import RecordError

__all__ = ["main", "build_report"]

log = logging.getLogger("regen_bench.reporting")


def _segmentation_note(results, data: str) -> str:
    """Caption sentence with the segmentation quality the Seg/SegW records carry (empty if none)."""
    rec = results.records[results.records["data"] == data] if "record" in results.records else []
    for r in (rec["record"] if len(rec) else []):
        q = r.get("segmentation") if isinstance(r, dict) else None
        if q:
            spr = q.get("segments_per_recording", {})
            return (f" Segments of the Seg/SegW cells: {q['source']} ({q['method']}); {q['valid']} of "
                    f"{q['recordings']} recordings valid (initiation, main, return: {q['valid_share']:.0%}), "
                    f"{spr.get('median', 0):g} segments per recording (max {spr.get('max', 0)}), "
                    f"{len(q.get('missing_main', []))} without a main segment.")
    return ""

def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in str(text)).strip("-") or "x"


def _rel(path: Path, out: Path) -> str:
    return path.relative_to(out).as_posix()


class _Report:
    """The files and index entries of one report build under ``out``."""

    def __init__(self, out: Path, figures: bool):
        self.out, self.figures = out, figures
        self.tables_dir, self.figures_dir, self.anim_dir = out / "tables", out / "figures", out / "animations"
        self.written: list[Path] = []
        self.artifacts: list[Artifact] = []

    def add_table(self, table, section: str) -> None:
        from regen_bench.reporting import tables as T

        if table is None:  # a table the records have no data for (e.g. bases of old records)
            return
        paths = T.write_table(table, self.tables_dir)
        self.written.extend(paths)
        self.artifacts.append(Artifact("table", table.title, table.caption,
                                       [_rel(p, self.out) for p in sorted(paths, key=_table_order)],
                                       html=T.to_html(table), section=section))

    def add_figure(self, paths, title: str, caption: str, section: str) -> None:
        if not paths:
            return
        self.written.extend(paths)
        self.artifacts.append(Artifact("figure", title, caption, [_rel(p, self.out) for p in paths],
                                       section=section))

    def draw(self, make, stem: str):
        from regen_bench.reporting import figures as F

        if not self.figures:
            return None
        fig = make()
        if fig is None:
            log.info("skipped %s: no data", stem)
            return None
        return F.save_figure(fig, self.figures_dir, stem)


def _submit_config_jobs(report: _Report, results: Results, pool, animations: bool, max_frames: int,
                        several: bool):
    """Per-configuration example figures and GIFs, submitted to the pool first (they overlap the rest)."""
    example_jobs, gif_jobs = [], []
    if not report.figures:
        return example_jobs, gif_jobs
    for data in results.datasets:
        for _, cfg in results.configurations(data).iterrows():
            if cfg["status"] != "done":
                continue
            ex = _config_examples(results, cfg)
            sfx = f"_{_slug(data)}" if several else ""
            label = config_label(cfg["model"], cfg["segmentation"], cfg["variant"])
            stem = f"examples_{_config_slug(cfg)}{sfx}"
            example_jobs.append((data, label, submit_job(pool, render_examples, ex, label,
                                                      report.figures_dir, stem)))
            if animations and not ex.empty:
                example = ex.sort_values("index").iloc[0]
                path = report.anim_dir / f"{_config_slug(cfg)}{sfx}.gif"
                gif_jobs.append((data, label, example, submit_job(
                    pool, render_gif, example, path, f"{label}: {example['class']}", max_frames)))
    return example_jobs, gif_jobs


def _add_dataset_sections(report: _Report, results: Results, summary, thesis, data: str,
                          several: bool) -> list[pd.DataFrame]:
    """The tables and summary figures of one data set; returns its confusion rows."""
    from regen_bench.reporting import figures as F
    from regen_bench.reporting import tables as T
    from regen_bench.reporting.leaderboard import leaderboard

    configs = results.configurations(data)
    sfx = f"_{_slug(data)}" if several else ""
    on = f" ({data})" if several else ""
    section = f"Tables{on}"
    note = T.revision_note(results.records, data)  # flags a run made at several git revisions
    report.add_table(T.table_43(summary, configs, data=data, several=several, note=note), section)
    report.add_table(T.table_44(summary, configs, data=data, several=several, note=note), section)
    report.add_table(leaderboard(results, summary, data=data, several=several), section)
    report.add_table(T.table_a1(results.records, results.trials, configs, data=data, several=several), section)
    report.add_table(T.basis_table(results, configs, data=data, several=several), section)
    report.add_table(T.thesis_comparison(results, thesis, data=data, several=several), section)
    confusion_rows = _confusion_rows(results, configs, F)
    section = f"Figures{on}"
    report.add_figure(report.draw(lambda: F.confusion_grid(results, data), f"fig_4_7_confusion{sfx}"),
                      f"Figure 4.7: confusion matrices{on}",
                      "Row-normalised confusion matrices (rows: true class) of the NN "
                      "classification per configuration; rows = model, columns = segmentation.", section)
    report.add_figure(report.draw(lambda: F.class_distribution_figure(results, data),
                                  f"fig_4_2_class_distribution{sfx}"),
                      f"Figure 4.2: class distribution{on}",
                      "Timesteps per interaction class (first row) and per segment class "
                      "(second row).", section)
    report.add_figure(report.draw(lambda: F.zcv_figure(results, data), f"fig_3_2_zcv{sfx}"),
                      f"Figure 3.2: zero-velocity segmentation{on}",
                      "One DOF: position with the steps where |velocity| enters/exits the "
                      "threshold band (top), velocity with the ±threshold band (bottom)."
                      + _segmentation_note(results, data), section)
    report.add_figure(report.draw(lambda: F.history_figure(results, data), f"fig_training_curves{sfx}"),
                      f"Training curves{on}",
                      "Train and validation loss per epoch, one panel per configuration and "
                      "network role (mean over seeds, band = min..max).", section)
    _add_learning_curves(report, results, configs, sfx, on, section)
    report.add_figure(report.draw(lambda: F.bip_time_figure(results, data), f"fig_bip_time{sfx}"),
                      f"BIP conditioning time{on}",
                      "Mean (filled) and p99 (hollow) BIP conditioning time against the number "
                      "of BIP DOFs per configuration and classification, benchmark curves "
                      "where present, and the 1/f real-time budgets.", section)
    from regen_bench.reporting.figures_phase import add_phase_figures  # per-recording MSE, phase per config
    add_phase_figures(report, results, data, several)
    return confusion_rows


def _add_learning_curves(report: _Report, results: Results, configs, sfx: str, on: str, section: str) -> None:
    """One learning-curve figure per cell (:mod:`regen_bench.reporting.figures_learning`) whose record has
    the search's curves; records written before them have the refits' curves only, in the training-curves
    figure (learning_curve_figure draws them too, but a figure per old cell would only repeat it)."""
    from regen_bench.reporting.collect import config_label
    from regen_bench.reporting.figures_learning import learning_curve_figure

    hist, records = results.history, results.records.set_index("cell_id")
    for _, cfg in configs.iterrows():
        for cid in sorted(cfg["cell_ids"]):
            rows = hist[hist["cell_id"] == cid] if not hist.empty else hist
            if rows.empty or "stage" not in rows or not (rows["stage"] == "search").any():
                continue
            label = config_label(cfg["model"], cfg["segmentation"], cfg["variant"])
            title = f"{label}: {cid}" if len(cfg["cell_ids"]) > 1 else label
            stem = f"fig_learning_{_config_slug(cfg)}{'_' + _slug(cid) if len(cfg['cell_ids']) > 1 else ''}{sfx}"
            record = records.loc[cid, "record"] if cid in records.index else None
            report.add_figure(report.draw(lambda r=rows, rec=record, t=title: learning_curve_figure(r, rec, t), stem),
                              f"Learning curves: {title}{on}",
                              "Loss per epoch of every search trial x fold (train blue, validation orange, "
                              "dots: validation-best epochs) and of the refits (black; dashed: the epochs "
                              "the refit trained, tuning.refit_epochs), per loss term; RWAE roles: each "
                              "term's share of the refit's training loss.", f"Learning curves{on}")


def _add_confusion_data(report: _Report, confusion_rows: list[pd.DataFrame]) -> None:
    from regen_bench.reporting import tables as T

    if not confusion_rows:
        return
    frame = pd.concat(confusion_rows, ignore_index=True)
    path = T.write_text(report.tables_dir / "confusion.csv", frame.to_csv(
        index=False, lineterminator="\n", float_format="%.12g"))
    report.written.append(path)
    report.artifacts.append(Artifact("data", "Confusion matrices (data)",
                                     "Row-normalised confusion matrices of Figure 4.7 as tidy "
                                     "rows (data, variant, model, segmentation, true, pred, value).",
                                     [_rel(path, report.out)], section="Data"))


def _collect_config_jobs(report: _Report, example_jobs, gif_jobs, several: bool,
                         progress: bool | None) -> None:
    """Wait for the per-configuration figures and GIFs and add them to the index."""
    for data, label, job in example_jobs:
        on = f" ({data})" if several else ""
        report.add_figure(job.result(), f"Examples: {label}{on}",
                          "One test interaction per class: observed agent (blue), recorded (black) "
                          "and generated (red, dashed) controlled agent; right hand x/y/z.",
                          f"Example interactions{on}")
    if not gif_jobs:
        return
    from tqdm import tqdm

    bar = tqdm(total=len(gif_jobs), desc="animations", unit="gif", leave=False,
               disable=None if progress is None else not progress)
    with bar:
        for data, label, example, job in gif_jobs:
            path = job.result()
            bar.update(1)
            report.written.append(path)
            on = f" ({data})" if several else ""
            report.artifacts.append(Artifact(
                "animation", f"Animation: {label}{on}",
                f"Test interaction '{example['name']}' ({example['class']}): observed agent "
                "(blue), recorded (grey) and generated (red, dashed) controlled agent in 3D.",
                [_rel(path, report.out)], section=f"Animations{on}"))


def _summary_lines(results: Results) -> list[str]:
    n_done = int((results.records["status"] == "done").sum())
    n_failed = int((results.records["status"] != "done").sum())
    return [revision_statement(results.records),
            f"{len(results.records)} cells ({n_done} done, {n_failed} failed) from "
            f"{results.records['sweep'].nunique()} sweep(s): "
            + ", ".join(sorted(results.records["sweep"].astype(str).unique())),
            "data set(s): " + ", ".join(results.datasets),
            "seeds per configuration: mean ± sample std where several; numbers rounded "
            "to 5 decimals; best per column in bold."]


def build_report(dirs: Sequence[str | Path], out: str | Path, *, figures: bool = True,
                 animations: bool = True, max_frames: int = 40, jobs: int | None = None,
                 progress: bool | None = None) -> list[Path]:
    """Build the whole report under ``out``; return every file written.

    ``figures=False`` writes the tables and the index only (fast);
    ``animations=False`` skips the GIFs; ``jobs``: worker processes for the
    per-configuration figures and GIFs (default: up to 2, one per CPU; 1 = no
    pool); ``progress``: tqdm bar for the GIFs (None: only on a terminal).
    ``out`` is claimed (:func:`~regen_bench.reporting.outdir.claim_out_dir`):
    a non-empty folder regen-report did not write is refused, and the files of
    an earlier build that this one did not write are removed.

    Raises :class:`ReportError` (a ``ValueError`` naming the file) when the
    results are missing, empty, of another format or lack a metric.
    """
    from regen_bench.reporting import figures as F
    from regen_bench.reporting import tables as T

    t0 = time.perf_counter()
    results = load_results(list(dirs))
    T.check_metrics(results.metrics, results.records)
    summary = T.summarise_metrics(results.metrics)
    thesis = T.load_thesis_values()
    several = len(results.datasets) > 1
    report = _Report(claim_out_dir(out), figures)
    has_configs = any((results.configurations(d)["status"] == "done").any() for d in results.datasets)
    pool = make_pool(jobs) if figures and has_configs else None
    try:
        example_jobs, gif_jobs = _submit_config_jobs(report, results, pool, animations, max_frames, several)
        confusion_rows = []
        with F.figure_style():
            for data in results.datasets:
                confusion_rows.extend(_add_dataset_sections(report, results, summary, thesis, data, several))
        _add_confusion_data(report, confusion_rows)
        for table in findings_tables(summary, results.records, revision=revision_statement(results.records)):
            report.add_table(table, "Findings")
        _collect_config_jobs(report, example_jobs, gif_jobs, several, progress)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    written = report.written + write_index(report.out, _sorted_sections(report.artifacts),
                                           title="ReGen benchmark report", summary=_summary_lines(results))
    remove_stale_files(report.out, written)
    log.info("report: %d files in %.1f s under %s", len(written), time.perf_counter() - t0, report.out)
    return written


def _table_order(path: Path) -> int:
    return {".md": 0, ".csv": 1, ".tex": 2}.get(path.suffix, 3)


def _sorted_sections(artifacts: list[Artifact]) -> list[Artifact]:
    seen = list(dict.fromkeys(a.section for a in artifacts))
    kinds = ("Findings", "Tables", "Figures", "Example", "Animation")
    sections = sorted(seen, key=lambda s: (next((i for i, k in enumerate(kinds) if s.startswith(k)),
                                                len(kinds)), seen.index(s)))
    return [a for s in sections for a in artifacts if a.section == s]


def _config_slug(cfg) -> str:
    parts = [cfg["model"], cfg["segmentation"]] + ([cfg["variant"]] if cfg["variant"] else [])
    return "_".join(_slug(p) for p in parts)


def _config_examples(results: Results, cfg) -> pd.DataFrame:
    ex = results.examples
    if ex.empty:
        return ex
    cells = [c for c in cfg["cell_ids"] if (ex["cell_id"] == c).any()]
    return ex[ex["cell_id"] == cells[0]] if cells else ex.iloc[0:0]


def _confusion_rows(results: Results, configs: pd.DataFrame, F) -> list[pd.DataFrame]:
    rows = []
    for _, cfg in configs[configs["status"] == "done"].iterrows():
        cm = results.confusion[results.confusion["cell_id"].isin(cfg["cell_ids"])]
        if cm.empty:
            continue
        frame = F.confusion_frame(cm)
        order = F.class_order(frame, F._class_names(results, cfg["cell_ids"]))
        rank = {c: i for i, c in enumerate(order)}
        frame = frame.sort_values(["true", "pred"], key=lambda s: s.map(rank)).reset_index(drop=True)
        for col in ("segmentation", "model", "variant", "data"):
            frame.insert(0, col, cfg[col])
        rows.append(frame)
    return rows


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="regen-report", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="*", default=["results"], metavar="RESULTS_DIR",
                   help="results folder(s) holding cell records (default: results/)")
    p.add_argument("--out", default=None,
                   help="output folder (default: sweeps/report/<results folder names>; the committed "
                        "reference report: --out report)")
    p.add_argument("--no-animations", action="store_true", help="skip the GIFs (the slow part)")
    p.add_argument("--tables-only", action="store_true", help="write the tables and the index only")
    p.add_argument("--max-frames", type=int, default=40, help="frames per GIF at most (default 40)")
    p.add_argument("-j", "--jobs", type=int, default=None,
                   help="worker processes for example figures and GIFs (default: up to 2)")
    p.add_argument("--mlflow", nargs="?", const=DEFAULT_TRACKING_URI, default=None,
                   metavar="URI", help="also export the records to an MLflow tracking store "
                   f"(default URI: {DEFAULT_TRACKING_URI}; needs pip install -e '.[mlflow]')")
    p.add_argument("--compare", nargs=2, metavar=("RUN_A", "RUN_B"), default=None,
                   help="print the paired differences A - B (CI, p) of every shared cell and metric "
                        "of two results folders instead of building a report")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.max_frames < 2:
        print("regen-report: error: --max-frames must be at least 2", file=sys.stderr)
        return 2
    if args.compare:
        from regen_bench.reporting.comparison import compare_runs, format_run_comparison
        try:
            print(format_run_comparison(compare_runs(*args.compare), *args.compare))
        except (ReportError, RecordError) as exc:
            print("regen-report: error: " + " ".join(str(exc).split()), file=sys.stderr)
            return 2
        return 0
    out = Path(args.out) if args.out else default_out_dir(args.results)
    try:
        paths = build_report(args.results, out, figures=not args.tables_only,
                             animations=not args.no_animations, max_frames=args.max_frames,
                             jobs=args.jobs)
        if args.mlflow:
            export_records(args.results, args.mlflow, report=out)
    except (ReportError, RecordError, OutDirError) as exc:
        print("regen-report: error: " + " ".join(str(exc).split()), file=sys.stderr)
        return 2
    log.info("wrote %d files", len(paths))
    print(out / "index.html")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
