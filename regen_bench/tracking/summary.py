"""End-of-sweep summary: one line per cell (status, time, stages reused, compute saved).

Wired as a Hydra callback (``hydra.callbacks.summary`` in ``conf/config.yaml``),
so it runs once after a multirun, whatever the launcher. A sweep runs every
cell; when a cell of this sweep failed, the summary names it and its reason,
and the process exits with status 1.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from hydra.experimental.callback import Callback

__all__ = ["SweepSummary", "summarise_sweep", "failed_cells", "preview_notice"]

log = logging.getLogger("regen_bench")


def preview_notice(profile: dict) -> str | None:
    """The warning a preview profile (``profile.preview: true``) prints first; None for the real protocol."""
    if not profile.get("preview"):
        return None
    return (f"profile={profile.get('name')} is a smoke-grade preview ({profile.get('epochs')} epochs, "
            f"{profile.get('n_trials')} trials x {profile.get('n_folds')} folds, {profile.get('refit_seeds')} "
            "refit seed(s)), not the thesis protocol; its numbers only show that the pipeline runs. "
            "The real thing: python -m regen_bench +sweep=ablation profile=thesis")


def summarise_sweep(sweep_dir: str | Path) -> str:
    """A plain-text table of the cells under ``results/<sweep>/``."""
    from tabulate import tabulate

    rows, saved, computed = [], 0.0, 0.0
    for status_path in sorted(Path(sweep_dir).glob("*/status.json")):
        st = json.loads(status_path.read_text())
        rec_path = status_path.parent / "record.json"
        stages = json.loads(rec_path.read_text()).get("stages", []) if rec_path.is_file() else []
        reused = [s for s in stages if s.get("reused")]
        cell_saved = sum(float(s.get("seconds", 0.0)) for s in reused)
        cell_computed = sum(float(s.get("seconds", 0.0)) for s in stages if not s.get("reused"))
        saved += cell_saved
        computed += cell_computed
        rows.append([st.get("cell"), st.get("status"), f"{float(st.get('seconds', 0.0)):.1f}",
                     f"{len(reused)}/{max(len(stages) - 1, 0)}", f"{cell_saved:.1f}",
                     (st.get("reason") or "")[:60]])
    table = tabulate(rows, headers=["cell", "status", "seconds", "stages reused", "compute saved [s]", "reason"])
    total = computed + saved
    share = 100.0 * saved / total if total > 0 else 0.0
    return f"{table}\nstage compute: {computed:.1f} s computed, {saved:.1f} s reused ({share:.0f} % saved)"


def failed_cells(sweep_dir: str | Path, since: float | None = None) -> dict[str, str]:
    """``{cell: reason}`` of the failed cells under ``sweep_dir`` (finished at or after ``since``)."""
    out = {}
    for status_path in sorted(Path(sweep_dir).glob("*/status.json")):
        st = json.loads(status_path.read_text())
        finished = st.get("finished")
        recent = since is None or (finished is not None and float(finished) >= since)
        if st.get("status") != "done" and recent:
            out[str(st.get("cell") or status_path.parent.name)] = str(st.get("reason") or "no reason recorded")
    return out


class SweepSummary(Callback):
    """Log :func:`summarise_sweep` at the end of a multirun; exit 1 when a cell of this sweep failed."""

    def __init__(self) -> None:
        self.started = time.time()

    def on_multirun_start(self, config, **kwargs) -> None:
        from omegaconf import OmegaConf

        self.started = time.time()
        notice = preview_notice(OmegaConf.to_container(config.profile, resolve=True))
        if notice:
            log.warning(notice)

    def on_multirun_end(self, config, **kwargs) -> None:
        sweep_dir = Path(config.paths.results) / str(config.sweep_name)
        try:
            log.info("sweep %s summary:\n%s", config.sweep_name, summarise_sweep(sweep_dir))
        except (OSError, ValueError, KeyError) as exc:  # a summary must never hide the sweep's outcome
            log.warning("could not summarise the sweep: %s", exc)
        failed = failed_cells(sweep_dir, since=self.started)
        if failed:
            log.error("sweep %s: %d cell(s) failed:\n%s", config.sweep_name, len(failed),
                      "\n".join(f"  {cell}: {reason}" for cell, reason in failed.items()))
            # Hydra turns a callback's exceptions into warnings; SystemExit is how a sweep reports failure
            raise SystemExit(1)
