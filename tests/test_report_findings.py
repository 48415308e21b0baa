"""The findings table: verdicts by the stated rule, its arithmetic, variants, revisions, references."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from regen_bench.reporting.cli import build_report
from regen_bench.reporting.collect import load_results
from regen_bench.reporting.findings import VERDICTS, combined_std, decide, findings_frame, run_settings
from regen_bench.reporting.findings_table import findings_summary_table, findings_table, findings_tables
from regen_bench.reporting.provenance import git_revisions, revision_statement
from regen_bench.reporting.tablebase import summarise_metrics

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "results" / "reference"
MODELS, SEGS = ("mtl_rwae", "rwae_cl", "cl"), ("seg", "segw", "noseg")
REV = "a" * 40

#: a thesis-like grid (Tables 4.3/4.4 pattern): every finding 1-5 and both baselines hold (finding 3,
#: "MTL neither improves nor worsens the reconstruction": equivalent within the ±10 % margin)
THESIS_LIKE = {
    ("cl", "seg", "bip_mse"): 1.0, ("cl", "segw", "bip_mse"): 1.1, ("cl", "noseg", "bip_mse"): 2.0,
    ("rwae_cl", "seg", "bip_mse"): 1.5, ("rwae_cl", "segw", "bip_mse"): 1.6, ("rwae_cl", "noseg", "bip_mse"): 2.5,
    ("rwae_cl", "*", "bip_time_mean_s"): 1e-4, ("cl", "*", "bip_time_mean_s"): 4e-4,
    ("mtl_rwae", "*", "mse"): 0.56, ("rwae_cl", "*", "mse"): 0.55, ("cl", "*", "mse"): math.nan,
    ("mtl_rwae", "noseg", "accuracy"): 0.97, ("rwae_cl", "noseg", "accuracy"): 0.75,
    ("cl", "noseg", "accuracy"): 0.75, ("*", "*", "accuracy"): 0.8,
}


def _base(spec: dict, model: str, seg: str, metric: str, default: float) -> float:
    for key in ((model, seg, metric), (model, "*", metric), ("*", seg, metric), ("*", "*", metric)):
        if key in spec:
            return spec[key]
    return default


def _record(model, seg, *, profile="quick", filter="ekf", library="per_class", anchor=False, rev=REV):
    return {"axes": {"model": model, "segmentation": seg, "filter": filter, "library": library},
            "config": {"profile": {"name": profile}, "bip": {"filter": filter, "library": library,
                                                             "anchor": anchor}},
            "environment": {"git_revision": rev} if rev else {}}


def make_run(rng, *, spec=THESIS_LIKE, seeds=(0, 1, 2), noise=0.01, data="synthetic", variant="",
             sweep="s", configs=None, baselines=True, **setting):
    """Tidy ``(records, metrics)`` frames of one run, as :func:`load_results` gives them.

    Every value is its ``spec`` base times (1 + noise * N(0, 1)) per seed; baselines (hold 3.0,
    linear accuracy 0.5) are written once (seed 0), as the baselines stage does.
    """
    records, rows = [], []
    for model, seg in configs or [(m, s) for m in MODELS for s in SEGS]:
        cell = f"{sweep}/{model}-{seg}"
        records.append({"cell_id": cell, "sweep": sweep, "data": data, "variant": variant, "model": model,
                        "segmentation": seg, "status": "done", "record": _record(model, seg, **setting)})
        tag = {"cell_id": cell, "sweep": sweep, "data": data, "variant": variant, "model": model,
               "segmentation": seg}
        for seed in seeds:
            for table, cls, metric, default in (("4.3", "nn", "accuracy", 0.6), ("4.3", "nn", "mse", 0.5),
                                                ("4.4", "optimal", "bip_mse", 1.0), ("4.4", "nn", "bip_mse", 1.2),
                                                ("4.4", "optimal", "bip_time_mean_s", 2e-4),
                                                ("4.4", "optimal", "bip_dofs", 24 if model != "cl" else 90)):
                value = _base(spec, model, seg, metric, default)
                if metric != "bip_dofs":
                    value *= 1.0 + noise * rng.standard_normal()
                rows.append({**tag, "seed": seed, "table": table, "classification": cls, "metric": metric,
                             "value": value})
        if baselines:
            rows.append({**tag, "seed": 0, "table": "4.4", "classification": "nn", "metric": "hold_mse", "value": 3.0})
            rows.append({**tag, "seed": 0, "table": "4.3", "classification": "linear", "metric": "accuracy",
                         "value": 0.5})
    return pd.DataFrame(records), pd.DataFrame(rows)


def _findings(*runs):
    records = pd.concat([r for r, _ in runs], ignore_index=True)
    metrics = pd.concat([m for _, m in runs], ignore_index=True)
    return findings_frame(summarise_metrics(metrics), records), records, metrics


def _verdicts(frame, finding):
    return frame.loc[frame["finding"] == finding, "verdict"].tolist()


def test_a_thesis_like_grid_makes_every_finding_hold():
    frame, _, _ = _findings(make_run(np.random.default_rng(0)))
    counts = frame["finding"].value_counts().to_dict()
    assert counts == {"1": 2, "2": 3, "3": 3, "4": 1, "5": 3, "B1": 9, "B2": 9}
    assert set(frame.loc[frame["finding"] != "3", "verdict"]) == {"holds"}, frame[["finding", "verdict"]]
    assert _verdicts(frame, "3") == ["equivalent"] * 3  # the claim of equivalence holds
    # MTL clearly worse (0.7 vs 0.55, beyond the margin): the claim is contradicted, not "holds"
    worse, _, _ = _findings(make_run(np.random.default_rng(0), spec={**THESIS_LIKE, ("mtl_rwae", "*", "mse"): 0.7}))
    assert _verdicts(worse, "3") == ["contradicted"] * 3
    four = frame[frame["finding"] == "4"].iloc[0]  # rwae_cl and cl tie: the first in thesis order
    assert (four["a_model"], four["b_model"], four["b_segmentation"]) == ("mtl_rwae", "rwae_cl", "noseg")
    two = frame[frame["finding"] == "2"]
    assert two["a_dofs"].tolist() == [24] * 3 and two["b_dofs"].tolist() == [90] * 3


@pytest.mark.parametrize("seg_mse, noise, seeds, verdict", [
    (1.0, 0.01, (0, 1, 2), "holds"),            # Seg far below No Seg (2.0)
    (3.0, 0.01, (0, 1, 2), "contradicted"),     # far above
    (2.0, 0.01, (0, 1, 2), "inconclusive"),     # equal up to the noise
    (1.0, 0.01, (0,), "inconclusive (single run)"),
])
def test_each_verdict_of_finding_1(seg_mse, noise, seeds, verdict):
    spec = {**THESIS_LIKE, ("cl", "seg", "bip_mse"): seg_mse, ("cl", "segw", "bip_mse"): seg_mse}
    frame, _, _ = _findings(make_run(np.random.default_rng(1), spec=spec, noise=noise, seeds=seeds))
    assert _verdicts(frame, "1") == [verdict, verdict]


def test_difference_and_combined_std_match_hand_computation():
    records, _ = make_run(np.random.default_rng(2), configs=[("cl", "seg"), ("cl", "noseg")], seeds=(0,))
    cells = dict(zip(records["segmentation"], records["cell_id"]))
    values = {"seg": [1.0, 1.2, 1.7], "noseg": [2.0, 2.5]}  # A: mean 1.3, s^2 0.13; B: mean 2.25, s^2 0.125
    metrics = pd.DataFrame([{"cell_id": cells[seg], "sweep": "s", "data": "synthetic", "variant": "",
                             "model": "cl", "segmentation": seg, "seed": i, "table": "4.4",
                             "classification": "optimal", "metric": "bip_mse", "value": v}
                            for seg, vs in values.items() for i, v in enumerate(vs)])
    row = findings_frame(summarise_metrics(metrics), records).set_index("finding").loc["1"]
    assert (row["a_n"], row["b_n"]) == (3, 2)
    assert (row["a_cells"], row["b_cells"]) == ("s/cl-seg", "s/cl-noseg")
    assert row["a_mean"] == pytest.approx(1.3) and row["b_mean"] == pytest.approx(2.25)
    assert row["a_std"] == pytest.approx(math.sqrt(0.13)) and row["b_std"] == pytest.approx(math.sqrt(0.125))
    assert row["difference"] == pytest.approx(-0.95)
    assert row["combined_std"] == pytest.approx(math.sqrt(0.13 / 3 + 0.125 / 2))  # 0.32532
    assert row["verdict"] == "holds"  # |-0.95| > 2 x 0.32532, the predicted sign (A < B)


def test_decide_and_combined_std_at_the_edges():
    assert combined_std(0.3, 3, math.nan, 1, constant_b=True) == pytest.approx(0.3 / math.sqrt(3))
    assert math.isnan(combined_std(0.3, 3, math.nan, 1))
    assert decide(-1.0, 0.5, 3, 3, -1) == "inconclusive"  # |d| = 2 SE exactly: not beyond it
    assert decide(-1.0, 0.49, 3, 3, -1) == "holds" and decide(-1.0, 0.49, 3, 3, +1) == "contradicted"
    assert decide(0.0, 0.0, 3, 3, -1) == "inconclusive"
    assert decide(0.5, math.nan, 1, 3, -1) == "inconclusive (single run)"
    assert decide(math.nan, math.nan, 0, 3, -1) == "not measured"


def test_a_baseline_counts_as_a_constant():
    frame, _, _ = _findings(make_run(np.random.default_rng(3), noise=0.05))
    b1 = frame[frame["finding"] == "B1"].iloc[0]
    assert b1["b_n"] == 1 and b1["b_std"] == 0.0 and b1["b_mean"] == 3.0
    assert b1["combined_std"] == pytest.approx(b1["a_std"] / math.sqrt(3))
    single, _, _ = _findings(make_run(np.random.default_rng(3), seeds=(0,)))
    assert set(_verdicts(single, "B1")) == {"inconclusive (single run)"}


def test_missing_metrics_and_failed_cells_are_not_measured():
    records, metrics = make_run(np.random.default_rng(4), baselines=False)
    records.loc[(records["model"] == "cl") & (records["segmentation"] == "noseg"), "status"] = "failed"
    frame, _, _ = _findings((records, metrics))
    assert set(_verdicts(frame, "B1")) == {"not measured"} and set(_verdicts(frame, "B2")) == {"not measured"}
    one = frame[frame["finding"] == "1"]
    assert set(one["verdict"]) == {"not measured"} and one["b_failed"].all()
    text = findings_table(summarise_metrics(metrics), records).text
    assert set(text.loc[text["Finding"].str.startswith("1."), "B: mean ± std (n)"]) == {"failed"}


def test_finding_6_appears_only_where_both_variants_exist():
    rng = np.random.default_rng(5)
    default = make_run(rng, variant="s", sweep="s")
    frame, records, metrics = _findings(default)
    assert not frame["finding"].str.startswith("6").any()
    caption = findings_table(summarise_metrics(metrics), records).caption
    assert "No rows here for finding(s) 6a, 6b" in caption
    worse = {**{k: v for k, v in THESIS_LIKE.items() if k[2] != "bip_mse"}, ("*", "*", "bip_mse"): 5.0}
    enkf = make_run(rng, spec=worse, variant="filter=enkf", sweep="s-enkf", filter="enkf",
                    configs=[(m, s) for m in ("rwae_cl", "cl") for s in SEGS])
    single = make_run(rng, spec=worse, variant="library=single", sweep="s-single", library="single",
                      configs=[("rwae_cl", "noseg"), ("cl", "noseg")])
    other_profile = make_run(rng, variant="filter=enkf thesis", sweep="t-enkf", filter="enkf", profile="thesis")
    frame, records, _ = _findings(default, enkf, single, other_profile)
    six_a, six_b = frame[frame["finding"] == "6a"], frame[frame["finding"] == "6b"]
    assert list(zip(six_a["a_model"], six_a["a_variant"], six_a["b_variant"])) == [
        ("rwae_cl", "s", "library=single"), ("cl", "s", "library=single")]
    assert set(six_a["verdict"]) == {"holds"}  # gated (A) < single (B)
    assert len(six_b) == 6 and set(six_b["b_variant"]) == {"s"} and set(six_b["a_variant"]) == {"filter=enkf"}
    assert set(six_b["verdict"]) == {"contradicted"}  # the EnKF cells are worse here
    settings = run_settings(records).set_index("variant")
    assert settings.loc["library=single", "library"] == "single" and settings.loc["filter=enkf", "filter"] == "enkf"
    assert not (frame["run"] == "library=single").any()  # findings 1-5 are about the gated library


def test_revision_statement_one_mixed_and_unknown():
    rng = np.random.default_rng(6)
    a, _ = make_run(rng, sweep="a", configs=[("cl", "seg")])
    assert revision_statement(a) == f"All records of this report come from git revision {REV}."
    b, _ = make_run(rng, sweep="b", configs=[("cl", "seg"), ("cl", "noseg")], rev="b" * 40)
    mixed = revision_statement(pd.concat([a, b], ignore_index=True))
    assert mixed.startswith("WARNING") and "a: aaaaaaaa" in mixed and "b: bbbbbbbb" in mixed
    c, _ = make_run(rng, sweep="c", configs=[("cl", "seg")], rev="")
    unknown = revision_statement(pd.concat([a, c], ignore_index=True))
    assert unknown.startswith("WARNING") and "c: unknown" in unknown
    assert git_revisions(pd.concat([a, c], ignore_index=True)) == {"a": [REV], "c": ["unknown"]}


def _check_a_seed_rule_row_by_hand(frame):
    """synthetic-thesis (3 refit seeds, no per-recording values): B2 of MTL RWAE (No Seg), from
    its metrics.csv: NN accuracy mean and sample std over the seeds vs the linear baseline (a
    constant), |d| > 2 SE decides."""
    m = pd.read_csv(REFERENCE / "synthetic-thesis" / "mtl_rwae-noseg" / "metrics.csv", dtype={"table": str})
    acc = m[(m.table == "4.3") & (m.classification == "nn") & (m.metric == "accuracy")]["value"]
    linear = m[(m.table == "4.3") & (m.classification == "linear") & (m.metric == "accuracy")]["value"].iloc[0]
    d, se = acc.mean() - linear, acc.std(ddof=1) / math.sqrt(len(acc))
    want = ("holds" if d > 0 else "contradicted") if abs(d) > 2 * se else "inconclusive"
    row = frame[(frame.run == "synthetic-thesis") & (frame.finding == "B2") & (frame.a_model == "mtl_rwae")
                & (frame.a_segmentation == "noseg")].iloc[0]
    assert row["unit"] == "seeds" and row["a_n"] == len(acc) == 3
    assert row["difference"] == pytest.approx(d) and row["combined_std"] == pytest.approx(se)
    assert row["verdict"] == want


def _check_a_recording_row_by_hand(frame):
    """synthetic-smoke (per-recording values): B2 of CL (No Seg), from its per_recording.csv: the
    NN minus the linear accuracy per test recording, its mean and the exact sign-flip p (every
    sign pattern enumerated); Holm can only raise p."""
    import itertools

    per = pd.read_csv(REFERENCE / "synthetic-smoke" / "cl-noseg" / "per_recording.csv")
    acc = per[per.metric == "accuracy"]
    nn = acc[acc.classification == "nn"].groupby("recording")["value"].mean()
    lin = acc[acc.classification == "linear"].set_index("recording")["value"]
    d = (nn - lin.loc[nn.index]).to_numpy()
    flips = [abs(np.mean(np.array(sign) * d)) for sign in itertools.product((-1, 1), repeat=d.size)]
    p = float(np.mean(np.array(flips) >= abs(d.mean()) - 1e-12))
    row = frame[(frame.run == "synthetic-smoke") & (frame.finding == "B2") & (frame.a_model == "cl")
                & (frame.a_segmentation == "noseg")].iloc[0]
    assert row["unit"] == "recordings" and row["n_units"] == d.size
    assert row["difference"] == pytest.approx(d.mean()) and row["p"] == pytest.approx(p)
    assert row["p_holm"] >= row["p"] and row["ci_low"] <= d.mean() <= row["ci_high"]
    want = ("holds" if d.mean() > 0 else "contradicted") if row["p_holm"] < 0.05 else "inconclusive"
    assert row["verdict"] == want


def test_committed_references_render_a_findings_table():
    results = load_results(REFERENCE)
    table = findings_table(summarise_metrics(results.metrics), results.records,
                           revision=revision_statement(results.records))
    frame = table.data
    for sweep in ("synthetic-smoke", "synthetic-quick"):
        mine = frame[frame["run"] == sweep]
        assert set(mine["finding"]) == {"1", "2", "3", "4", "5", "B1", "B2"}, sweep
        assert mine["a_n"].gt(0).all() and mine["b_n"].gt(0).all(), sweep  # their records have every row
    assert set(frame["verdict"]) <= set(VERDICTS) and len(table.text) == len(frame)
    _check_a_seed_rule_row_by_hand(frame)
    _check_a_recording_row_by_hand(frame)
    revisions = {r for revs in git_revisions(results.records).values() for r in revs}
    if len(revisions) == 1:
        assert f"git revision {revisions.pop()}" in table.caption
    else:
        assert "WARNING" in table.caption and all(s in table.caption for s in results.records["sweep"].unique())


def test_report_states_the_revision_and_warns_on_a_mixed_one(tmp_path):
    src = REFERENCE / "synthetic-smoke"
    shutil.copytree(src, tmp_path / "res" / "synthetic-smoke")
    build_report([tmp_path / "res"], tmp_path / "one", figures=False)
    rev = json.loads((src / "cl-seg" / "record.json").read_text())["environment"]["git_revision"]
    index = (tmp_path / "one" / "index.md").read_text()
    assert f"All records of this report come from git revision {rev}." in index
    assert "## Findings" in index and (tmp_path / "one" / "tables" / "findings.csv").exists()
    path = tmp_path / "res" / "synthetic-smoke" / "cl-seg" / "record.json"
    record = json.loads(path.read_text())
    record["environment"]["git_revision"] = "f" * 40
    path.write_text(json.dumps(record))
    build_report([tmp_path / "res"], tmp_path / "two", figures=False)
    for text in ((tmp_path / "two" / "index.md").read_text(),
                 (tmp_path / "two" / "tables" / "findings.md").read_text()):
        assert "WARNING: the records do not all come from one known git revision" in text
        assert f"synthetic-smoke: {rev[:8]}, ffffffff" in text or f"synthetic-smoke: ffffffff, {rev[:8]}" in text


def _as_variant(root: Path, sweep: str, cells: list[str], **bip) -> None:
    """A copy of the smoke reference's ``cells`` as sweep ``sweep`` run with the BIP options ``bip``."""
    for cell in cells:
        shutil.copytree(REFERENCE / "synthetic-smoke" / cell, root / sweep / cell)
        for name in ("record.json", "status.json"):
            path = root / sweep / cell / name
            record = json.loads(path.read_text())
            record["sweep"] = sweep
            record["axes"].update(bip)
            if "config" in record:
                record["config"]["bip"].update(bip)
            path.write_text(json.dumps(record))


def test_variant_sweeps_of_real_records_pair_with_the_default_run(tmp_path):
    root = tmp_path / "res"
    shutil.copytree(REFERENCE / "synthetic-smoke", root / "synthetic-smoke")
    _as_variant(root, "synthetic-smoke-enkf", ["cl-seg", "cl-noseg"], filter="enkf")
    _as_variant(root, "synthetic-smoke-single", ["cl-noseg", "rwae_cl-noseg"], filter="enkf", library="single")
    results = load_results(root)
    frame = findings_frame(summarise_metrics(results.metrics), results.records)
    six_b = frame[frame["finding"] == "6b"]
    assert list(zip(six_b["a_variant"], six_b["b_variant"], six_b["a_segmentation"])) == [
        ("filter=enkf", "", "seg"), ("filter=enkf", "", "noseg")]
    assert six_b["difference"].tolist() == [0.0, 0.0]  # copies of the same records
    # the smoke records carry per_recording.csv: paired by test recording, identical copies give d = 0
    assert set(six_b["verdict"]) == {"inconclusive"}
    six_a = frame[frame["finding"] == "6a"]  # single (enkf) pairs with the gated run of its filter
    assert list(zip(six_a["a_variant"], six_a["b_variant"], six_a["a_model"])) == [
        ("filter=enkf", "filter=enkf library=single", "cl")]


def test_an_anchored_sweep_is_a_variant_of_its_own(tmp_path):
    """bip=anchored sweeps of a grid are labelled by their setting, not by their sweep name, and
    pair only with anchored runs (finding 6 compares like with like)."""
    root = tmp_path / "res"
    shutil.copytree(REFERENCE / "synthetic-smoke", root / "synthetic-smoke")
    cells = sorted(p.name for p in (REFERENCE / "synthetic-smoke").iterdir() if (p / "status.json").is_file())
    _as_variant(root, "synthetic-smoke-anchored", cells, anchor=True)
    _as_variant(root, "synthetic-smoke-enkf", ["cl-noseg"], filter="enkf")
    results = load_results(root)
    variants = results.records.groupby("sweep")["variant"].agg(lambda v: set(v))
    assert variants.to_dict() == {"synthetic-smoke": {""}, "synthetic-smoke-anchored": {"bip=anchored"},
                                  "synthetic-smoke-enkf": {"filter=enkf"}}
    frame = findings_frame(summarise_metrics(results.metrics), results.records)
    runs = frame.groupby("run")["anchored"].agg(lambda v: set(v)).to_dict()
    assert runs["bip=anchored"] == {"anchored"} and runs["synthetic-smoke"] == {"unanchored"}
    six_b = frame[frame["finding"] == "6b"]  # the unanchored EnKF cell pairs with the unanchored EKF run only
    assert list(zip(six_b["a_variant"], six_b["b_variant"])) == [("filter=enkf", "")]
    assert len(frame[(frame["run"] == "bip=anchored") & (frame["finding"] == "1")]) == 2


def test_the_summary_tallies_each_runs_verdicts_per_finding():
    rng = np.random.default_rng(5)
    default = make_run(rng, variant="s", sweep="s")
    worse = {**{k: v for k, v in THESIS_LIKE.items() if k[2] != "bip_mse"}, ("*", "*", "bip_mse"): 5.0}
    enkf = make_run(rng, spec=worse, variant="filter=enkf", sweep="s-enkf", filter="enkf",
                    configs=[(m, s) for m in ("rwae_cl", "cl") for s in SEGS])
    frame, records, metrics = _findings(default, enkf)
    table = findings_summary_table(frame)
    text = table.text.set_index("Run")
    assert list(text.index) == ["s", "filter=enkf"]
    for (run, finding), group in frame.groupby(["run", "finding"]):
        cell = text.loc[run, next(c for c in text.columns if c.startswith(f"{finding}. "))]
        counts = group["verdict"].value_counts()
        assert sum(int(part.split(" ", 1)[0]) for part in cell.split(", ")) == len(group), (run, finding)
        for verdict, n in counts.items():  # every verdict's count appears in the cell
            word = "single run" if verdict == "inconclusive (single run)" else verdict
            assert f"{n} {word}" in cell, (run, finding, cell)
    assert text.loc["filter=enkf", "6a. Gated library beats single eBIP"] == "-"  # no single-library run
    assert text.loc["s", "6b. EnKF beats EKF"] == "-"  # 6b rows belong to the EnKF run
    assert len(table.data) == len(table.text)  # the CSV has the page's rows
    assert int(table.data.filter(regex=r"^(\d|B|6)").to_numpy().sum()) == len(frame)
    assert table.data.set_index("run").loc["filter=enkf", "6b_contradicted"] == (frame["finding"] == "6b").sum()
    both = findings_tables(summarise_metrics(metrics), records, revision="rev sentence.")
    assert [t.name for t in both] == ["findings", "findings_summary"] and both[1].caption.endswith("rev sentence.")


def _per_recording(records, spec, rng, n=16, noise=0.02, linear=0.5):
    """per_recording rows of every cell of ``records``: NN accuracy per test recording = spec base
    + a recording effect shared by all configurations (the pairing) + noise; linear baseline rows."""
    effect = rng.normal(0, 0.05, n)
    rows = []
    for r in records.to_dict("records"):
        tag = {k: r[k] for k in ("data", "variant", "model", "segmentation")}
        base = _base(spec, r["model"], r["segmentation"], "accuracy", 0.6)
        for seed in (0, 1, 2):
            rows += [{**tag, "cell": r["cell_id"], "seed": seed, "fold": 0, "classification": "nn",
                      "recording": i, "metric": "accuracy", "value": base + effect[i] + noise * rng.normal()}
                     for i in range(n)]
        rows += [{**tag, "cell": r["cell_id"], "seed": 0, "fold": 0, "classification": "linear", "recording": i,
                  "metric": "accuracy", "value": linear + effect[i]} for i in range(n)]
    return pd.DataFrame(rows)


def test_per_recording_values_decide_with_holm_and_finding_4_is_an_intersection_union_test():
    rng = np.random.default_rng(3)
    records, metrics = make_run(rng)
    summary = summarise_metrics(metrics)
    frame = findings_frame(summary, records, _per_recording(records, THESIS_LIKE, rng))
    b2 = frame[frame["finding"] == "B2"]
    assert set(b2["unit"]) == {"recordings"} and (b2["n_units"] == 16).all()
    assert set(b2["verdict"]) == {"holds"} and (b2["p_holm"] >= b2["p"]).all() and (b2["ci_low"] > 0).all()
    assert set(frame.loc[frame["finding"] == "1", "unit"]) == {"seeds"}  # no per-recording BIP rows here
    four = frame[frame["finding"] == "4"].iloc[0]
    assert four["unit"] == "recordings" and four["verdict"] == "holds"
    # MTL RWAE beats CL but not RWAE + CL: the IUT cannot hold (no 'best other' chosen on test data)
    tie = {**THESIS_LIKE, ("rwae_cl", "noseg", "accuracy"): 0.97}
    four = findings_frame(summary, records, _per_recording(records, tie, rng)).query("finding == '4'").iloc[0]
    assert four["verdict"] == "inconclusive" and four["b_model"] == "rwae_cl"
    worse = {**THESIS_LIKE, ("cl", "noseg", "accuracy"): 1.1}
    four = findings_frame(summary, records, _per_recording(records, worse, rng)).query("finding == '4'").iloc[0]
    assert four["verdict"] == "contradicted" and four["b_model"] == "cl"


def test_tuned_and_displacement_runs_are_variants_that_pair_only_like_with_like(tmp_path):
    """bip=tuned (selection cv) and model.input=displacement records are runs of their own: 6c
    compares the tuned run with the thesis-selection run, and the EnKF run pairs with the thesis
    run only (not with the tuned or the displacement run, which share its filter and library)."""
    root = tmp_path / "res"
    shutil.copytree(REFERENCE / "synthetic-smoke", root / "synthetic-smoke")
    _as_variant(root, "synthetic-smoke-tuned", ["cl-seg", "cl-noseg"], selection="cv")
    _as_variant(root, "synthetic-smoke-enkf", ["cl-noseg"], filter="enkf")
    _as_variant(root, "synthetic-smoke-displacement", ["cl-noseg"])
    for name in ("record.json", "status.json"):
        path = root / "synthetic-smoke-displacement" / "cl-noseg" / name
        record = json.loads(path.read_text())
        if "config" in record:
            record["config"]["model"]["input"] = "displacement"
        path.write_text(json.dumps(record))
    results = load_results(root)
    variants = results.records.groupby("sweep")["variant"].agg(lambda v: set(v)).to_dict()
    assert variants == {"synthetic-smoke": {""}, "synthetic-smoke-tuned": {"bip=tuned"},
                        "synthetic-smoke-enkf": {"filter=enkf"},
                        "synthetic-smoke-displacement": {"input=displacement"}}
    frame = findings_frame(summarise_metrics(results.metrics), results.records)
    six_c = frame[frame["finding"] == "6c"]
    assert list(zip(six_c["a_variant"], six_c["b_variant"], six_c["a_segmentation"])) == [
        ("bip=tuned", "", "seg"), ("bip=tuned", "", "noseg")]
    six_b = frame[frame["finding"] == "6b"]
    assert list(zip(six_b["a_variant"], six_b["b_variant"])) == [("filter=enkf", "")]
    settings = run_settings(results.records).set_index("variant")
    assert settings.loc["bip=tuned", "selection"] == "cv" and settings.loc["", "selection"] == "intprim"
    assert settings.loc["input=displacement", "input"] == "displacement"
    assert set(frame.loc[frame["run"] == "input=displacement", "finding"]) <= {"B1", "B2"}
