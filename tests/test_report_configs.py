"""New names, several sweeps and data sets, tolerant readers; plot functions on their own."""

from __future__ import annotations

import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import pandas as pd  # noqa: E402

from regen_bench.reporting.cli import build_report  # noqa: E402
from regen_bench.reporting.collect import load_results, sort_configurations  # noqa: E402
from regen_bench.reporting import figures as F  # noqa: E402
from regen_bench.reporting import tables as T  # noqa: E402

from _report_fixtures import write_fake_sweep  # noqa: E402


def test_new_model_and_segmentation_names_appear_without_code_changes(tmp_path):
    write_fake_sweep(tmp_path / "results", models=("gru_cl", "mtl_rwae"),
                     segmentations=("seg", "zz_new"), seeds=(3,), failed=False)
    build_report([tmp_path / "results"], tmp_path / "out", figures=False)
    t43 = pd.read_csv(tmp_path / "out" / "tables" / "table_4_3.csv", keep_default_na=False)
    t43 = t43[~t43["model"].isin(["majority", "linear"])]
    assert list(zip(t43["model"], t43["segmentation"])) == [
        ("mtl_rwae", "seg"), ("mtl_rwae", "zz_new"), ("gru_cl", "seg"), ("gru_cl", "zz_new")]
    md = (tmp_path / "out" / "tables" / "table_4_3.md").read_text()
    assert "gru_cl" in md and "zz_new" in md and "±" not in md.split("\n\n", 1)[1]  # one seed
    comparison = pd.read_csv(tmp_path / "out" / "tables" / "thesis_comparison.csv",
                             keep_default_na=False)
    assert ("gru_cl", "zz_new") in set(zip(comparison["model"], comparison["segmentation"]))


def test_new_configuration_gets_its_own_panel(tmp_path):
    write_fake_sweep(tmp_path / "results", models=("gru_cl", "cl"), segmentations=("noseg",),
                     seeds=(0,), failed=False, bench=False)
    results = load_results(tmp_path / "results")
    with F.figure_style():
        fig = F.confusion_grid(results, "buetepage")
        titles = {ax.get_title() for ax in fig.axes}
        plt.close(fig)
    assert titles >= {"CL (No Seg)", "gru_cl (No Seg)"}


def test_sweeps_with_disjoint_seeds_pool_and_overlapping_ones_stay_apart(tmp_path):
    grid = dict(models=("cl",), segmentations=("seg",), failed=False, bench=False)
    write_fake_sweep(tmp_path / "a", sweep="s0", seeds=(0,), **grid)
    write_fake_sweep(tmp_path / "b", sweep="s1", seeds=(1,), seed=1, **grid)
    write_fake_sweep(tmp_path / "c", sweep="s2", seeds=(1,), seed=2, **grid)
    pooled = load_results([tmp_path / "a", tmp_path / "b"])
    configs = pooled.configurations()
    assert len(configs) == 1 and configs["n_cells"].iloc[0] == 2
    table = T.table_43(T.summarise_metrics(pooled.metrics), configs)
    assert table.data["n_seeds"].tolist()[0] == 2 and "±" in table.text["CEL"].iloc[0]
    apart = load_results([tmp_path / "b", tmp_path / "c"]).configurations()
    assert sorted(apart["variant"]) == ["s1", "s2"]
    assert all(ids[0].startswith(("b/", "c/")) for ids in apart["cell_ids"])


def test_several_datasets_give_one_table_each(tmp_path):
    grid = dict(models=("cl",), segmentations=("seg", "noseg"), failed=False, bench=False)
    write_fake_sweep(tmp_path / "results", sweep="syn", data="synthetic", **grid)
    write_fake_sweep(tmp_path / "results", sweep="bue", data="buetepage", **grid)
    build_report([tmp_path / "results"], tmp_path / "out", figures=False)
    names = sorted(p.name for p in (tmp_path / "out" / "tables").glob("table_4_3*.csv"))
    assert names == ["table_4_3_buetepage.csv", "table_4_3_synthetic.csv"]


def test_failed_cell_without_record_is_named_from_its_folder(tmp_path):
    sweep = write_fake_sweep(tmp_path / "results", models=("cl",), segmentations=("seg",),
                             seeds=(0,), bench=False)
    (sweep / "model=transformer_cl,segmentation=seg" / "record.json").unlink()
    results = load_results(tmp_path / "results")
    failed = results.records[results.records["status"] == "failed"].iloc[0]
    # the only data set of the other cells
    assert (failed["model"], failed["segmentation"], failed["data"]) == ("transformer_cl", "seg", "buetepage")


def test_best_params_fall_back_to_trials(tmp_path):
    sweep = write_fake_sweep(tmp_path / "results", models=("rwae_cl",), segmentations=("seg",),
                             seeds=(0,), failed=False, bench=False)
    import json

    path = sweep / "model=rwae_cl,segmentation=seg" / "record.json"
    record = json.loads(path.read_text())
    best = record.pop("best_params")
    path.write_text(json.dumps(record))
    results = load_results(tmp_path / "results")
    table = T.table_a1(results.records, results.trials, results.configurations())
    rows = table.data[table.data["model"] == "rwae_cl"].set_index("role")
    assert float(rows.loc["rwae", "lam"]) == round(best["rwae"]["lam"], 5)


def test_sort_configurations_thesis_order():
    frame = pd.DataFrame({"data": "d", "variant": "", "model": ["zz", "cl", "aa", "mtl_rwae", "rwae_cl"],
                          "segmentation": ["seg", "noseg", "x", "segw", "seg"]})
    out = sort_configurations(frame)
    assert list(out["model"]) == ["mtl_rwae", "rwae_cl", "cl", "aa", "zz"]


def test_format_value():
    assert T.format_value(0.123456789) == "0.12346"
    assert T.format_value(1.0, 0.25, 3) == "1.00000 ± 0.25000"
    assert T.format_value(float("nan")) == "-"
    assert T.format_value(-1e-9) == "0.00000"


def test_plot_confusion_takes_a_frame_and_an_axes():
    classes = ["a", "b", "c"]
    rng = np.random.default_rng(0)
    rows = []
    for seed in (0, 1):
        m = rng.dirichlet(np.ones(3), size=3)
        rows += [(seed, t, p, m[i, j]) for i, t in enumerate(classes) for j, p in enumerate(classes)]
    frame = F.confusion_frame(pd.DataFrame(rows, columns=["seed", "true", "pred", "value"]))
    assert np.allclose(frame.groupby("true")["value"].sum(), 1.0)
    fig, ax = plt.subplots()
    F.plot_confusion(ax, frame, classes)
    assert [t.get_text() for t in ax.get_xticklabels()] == classes
    plt.close(fig)


def test_examples_without_edges_animate_as_points(tmp_path):
    from regen_bench.reporting.animation import animate_example

    rng = np.random.default_rng(0)
    example = pd.Series({"observed": rng.normal(size=(5, 9)), "recorded": rng.normal(size=(5, 9)),
                         "generated": rng.normal(size=(5, 9)), "fps": 5.0, "skeleton_edges": None,
                         "labels": np.array(["a"] * 5)})
    path = animate_example(example, tmp_path / "x.gif", max_frames=4)
    assert path.stat().st_size > 0
    assert F.pick_dofs(None, 9) == [6, 7, 8]
    assert F.pick_dofs(["Head_x", "RightHand_x", "RightHand_y", "RightHand_z"], 4) == [1, 2, 3]
    shutil.rmtree(tmp_path)


def test_the_thesis_comparison_uses_the_thesis_profile_run_or_refuses(tmp_path):
    grid = dict(models=("cl",), segmentations=("seg",), failed=False, bench=False, seeds=(0,))
    write_fake_sweep(tmp_path / "r", sweep="synthetic-quick", profile="quick", **grid)
    build_report([tmp_path / "r"], tmp_path / "out1", figures=False)
    md = (tmp_path / "out1" / "tables" / "thesis_comparison.md").read_text()
    assert "no thesis-profile run of buetepage" in md
    # a thesis-profile sweep of the same grid (same seed: a variant of its own) is the one compared
    write_fake_sweep(tmp_path / "r", sweep="synthetic-thesis", profile="thesis", seed=1, **grid)
    build_report([tmp_path / "r"], tmp_path / "out2", figures=False)
    md = (tmp_path / "out2" / "tables" / "thesis_comparison.md").read_text()
    assert "Run compared: synthetic-thesis (thesis profile)" in md and "single run" in md
    comparison = pd.read_csv(tmp_path / "out2" / "tables" / "thesis_comparison.csv", keep_default_na=False)
    results = load_results(tmp_path / "r")
    ours = results.metrics[(results.metrics["sweep"] == "synthetic-thesis")
                           & (results.metrics["metric"] == "accuracy")
                           & (results.metrics["classification"] == "nn")]["value"].mean()
    row = comparison[(comparison["metric"] == "accuracy") & (comparison["model"] == "cl")]
    assert float(row["ours_mean"].iloc[0]) == pytest.approx(ours, abs=1e-5)
    times = comparison[(comparison["metric"] == "bip_time_mean_s") & (comparison["model"] == "cl")
                       & (comparison["segmentation"] == "seg")]
    assert len(times) == 2  # optimal and NN
    assert times["difference"].eq("").all() and (times["ratio"].astype(float) > 0).all()


def test_joint_angle_records_show_their_rmse_in_degrees(tmp_path):
    """A data set whose records carry bip_rmse_deg (a robot's joint angles) gets 'RMSE [deg]' in
    Table 4.4, with the hold baseline in degrees; other data sets keep 'RMSE [cm]'."""
    write_fake_sweep(tmp_path / "results", sweep="hr", data="buetepage_hr", models=("cl",),
                     segmentations=("noseg",), seeds=(0,), failed=False, bench=False)
    write_fake_sweep(tmp_path / "results", sweep="hh", data="nuisi", models=("cl",),
                     segmentations=("noseg",), seeds=(0,), failed=False, bench=False)
    for path in (tmp_path / "results" / "hr").glob("*/metrics.csv"):
        m = pd.read_csv(path)
        cm = m["metric"].isin(["bip_rmse_cm", "hold_rmse_cm"])
        deg = m[cm].assign(metric=m.loc[cm, "metric"].str.replace("_cm", "_deg"), value=12.5)
        m.loc[cm, "value"] = np.nan
        pd.concat([m, deg], ignore_index=True).to_csv(path, index=False)
    results = load_results(tmp_path / "results")
    summary = T.summarise_metrics(results.metrics)
    hr = T.table_44(summary, results.configurations("buetepage_hr"), data="buetepage_hr", several=True)
    hh = T.table_44(summary, results.configurations("nuisi"), data="nuisi", several=True)
    assert "RMSE [deg]" in " ".join(hr.text.columns) and "RMSE [cm]" not in " ".join(hr.text.columns)
    assert "RMSE [cm]" in " ".join(hh.text.columns) and "RMSE [deg]" not in " ".join(hh.text.columns)
    col = next(c for c in hr.text.columns if c.startswith("RMSE [deg]"))
    labels = hr.text.iloc[:, 0].tolist()
    hold = labels.index(next(lab for lab in labels if lab.startswith("Hold")))
    assert hr.text[col].iloc[0] == "12.50000" and hr.text[col].iloc[hold] == "12.50000"


def test_the_thesis_comparison_prefers_the_thesis_bip_setting_over_its_variants(tmp_path):
    import json

    grid = dict(models=("cl",), segmentations=("seg", "noseg"), failed=False, bench=False, seeds=(0,))
    write_fake_sweep(tmp_path / "r", sweep="d-thesis", profile="thesis", **grid)
    for name, bip in (("d-thesis-enkf", {"filter": "enkf"}), ("d-thesis-zz", {"anchor": True})):
        sweep = write_fake_sweep(tmp_path / "r", sweep=name, profile="thesis", seed=2, **grid)
        for path in sweep.glob("*/record.json"):  # a BIP variant of the same grid
            record = json.loads(path.read_text())
            record["axes"].update({k: v for k, v in bip.items() if k != "anchor"})
            record.setdefault("config", {}).setdefault("bip", {}).update(bip)
            path.write_text(json.dumps(record))
    build_report([tmp_path / "r"], tmp_path / "out", figures=False)
    md = (tmp_path / "out" / "tables" / "thesis_comparison.md").read_text()
    assert "Run compared: d-thesis (thesis profile)" in md
