"""Which run a table shows: the BIP basis chosen per primitive, and mixed git revisions."""

from __future__ import annotations

import pandas as pd

from regen_bench.reporting.collect import model_label, segmentation_label
from regen_bench.reporting.tablebase import Table, status_text, table_suffix

__all__ = ["basis_table", "revision_note", "revision_statement", "git_revisions", "UNCOMMITTED"]

UNCOMMITTED = "+uncommitted"


def git_revisions(records: pd.DataFrame, data: str | None = None) -> dict[str, list[str]]:
    """Per sweep of ``data`` (every data set when None), the sorted git revisions of its records.

    A record without ``environment.git_revision`` (or without record.json) counts as "unknown"; one
    computed from uncommitted code (``environment.git_dirty``) as its revision + :data:`UNCOMMITTED`.
    """
    out: dict[str, set] = {}
    rows = records if data is None else records[records["data"].astype(str) == str(data)]
    for _, rec in rows.iterrows():
        record = rec["record"] if "record" in rows and isinstance(rec["record"], dict) else {}
        env = record.get("environment") or {}
        rev = env.get("git_revision")
        rev = (str(rev) + (UNCOMMITTED if env.get("git_dirty") else "")) if rev else "unknown"
        out.setdefault(str(rec["sweep"]), set()).add(rev)
    return {s: sorted(v) for s, v in sorted(out.items())}


def revision_note(records: pd.DataFrame, data: str) -> str:
    """A caption sentence flagging sweeps whose records come from more than one git revision."""
    mixed = {s: r for s, r in git_revisions(records, data).items() if len(r) > 1}
    if not mixed:
        return ""
    parts = "; ".join(f"{s}: {', '.join(_short(v) for v in revs)}" for s, revs in mixed.items())
    return (f" WARNING: records of one run come from more than one git revision ({parts}); "
            "their numbers may not be comparable.")


def revision_statement(records: pd.DataFrame) -> str:
    """One sentence naming the single git revision of every record, or a WARNING listing each
    sweep's revisions when there are several or an unknown one (a record without its revision)."""
    revisions = git_revisions(records)
    every = sorted({r for revs in revisions.values() for r in revs})
    if len(every) == 1 and every[0] != "unknown" and not every[0].endswith(UNCOMMITTED):
        return f"All records of this report come from git revision {every[0]}."
    parts = "; ".join(f"{s}: {', '.join(_short(r) for r in revs)}" for s, revs in revisions.items())
    dirty = any(r.endswith(UNCOMMITTED) for r in every)
    return (f"WARNING: the records do not all come from one known git revision ({parts}); "
            "numbers of different revisions may not be comparable."
            + (f" '{UNCOMMITTED}': computed from code (regen_bench/, conf/, pyproject.toml) with uncommitted "
               "changes against that revision." if dirty else ""))


def _short(rev: str) -> str:
    return rev[:8] + (UNCOMMITTED if rev.endswith(UNCOMMITTED) else "")


def basis_table(results, configs: pd.DataFrame, *, data: str | None = None,
                several: bool = False) -> Table | None:
    """The basis BIC chose for each class's primitive, per configuration (seeds joined by " / ").

    None when no record of ``data`` carries ``bip_basis.csv`` (records older than it).
    """
    basis = results.basis
    cells = [c for ids in configs["cell_ids"] for c in ids]
    if basis.empty or not basis["cell_id"].isin(cells).any():
        return None
    classes = list(dict.fromkeys(basis.loc[basis["cell_id"].isin(cells), "class"].astype(str)))
    with_variant = bool((configs["variant"].astype(str) != "").any())
    labels = ["Model", "Segmentation"] + (["Variant"] if with_variant else [])
    text_rows, data_rows, spans = [], [], {}
    for _, cfg in configs.iterrows():
        label = [model_label(cfg["model"]), segmentation_label(cfg["segmentation"])] + \
            ([str(cfg["variant"])] if with_variant else [])
        b = basis[basis["cell_id"].isin(cfg["cell_ids"])]
        chosen = {str(c): " / ".join(dict.fromkeys(g.sort_values("seed")["basis"].astype(str)))
                  for c, g in b.groupby("class", sort=False)}
        if cfg["status"] != "done":
            spans[len(text_rows)] = len(labels)
            chosen = {c: "" for c in classes}
            chosen[classes[0]] = status_text(cfg)
        text_rows.append(label + [chosen.get(c, "-") for c in classes])
        data_rows.append({"model": cfg["model"], "segmentation": cfg["segmentation"], "variant": cfg["variant"],
                          "status": status_text(cfg), **{c: chosen.get(c, "") for c in classes}})
    cols = labels + classes
    text = pd.DataFrame(text_rows, columns=cols)
    where = f" on {data}" if several else ""
    return Table(name=f"bip_basis{table_suffix(data, several)}", title=f"BIP basis per primitive{where}",
                 caption="The basis chosen by BIC for each class's primitive (thesis 4.2.2) from the grid "
                         "in conf/bip/default.yaml: kind(number of functions, Gaussian variance); seeds "
                         "that chose differently are joined by ' / '; 'none': too few training demos; "
                         "'-': the record predates the basis record or the class is not in its setting.",
                 data=pd.DataFrame(data_rows), text=text, bold=pd.DataFrame(False, index=text.index, columns=cols),
                 latex_columns=cols, n_label_columns=len(labels), spans=spans)
