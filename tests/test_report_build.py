"""regen-report on a fake 3 x 3 sweep (+ one failed cell): every file, every configuration."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from regen_bench.reporting.cli import main
from regen_bench.reporting.collect import model_label, segmentation_label

from _report_fixtures import write_fake_sweep

CONFIGS = [(m, s) for m in ("mtl_rwae", "rwae_cl", "cl") for s in ("seg", "segw", "noseg")]
FAILED = ("transformer_cl", "seg")
TABLES = ("table_4_3", "table_4_4", "table_A_1", "bip_basis", "thesis_comparison")
FIGURES = ("fig_4_7_confusion", "fig_4_2_class_distribution", "fig_3_2_zcv", "fig_training_curves",
           "fig_bip_time") + tuple(f"examples_{m}_{s}" for m, s in CONFIGS) \
    + tuple(f"fig_learning_{m}_{s}" for m, s in CONFIGS)  # one learning-curve figure per cell


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    write_fake_sweep(root / "results")
    assert main([str(root / "results"), "--out", str(root / "report"), "--max-frames", "6"]) == 0
    return root, root / "report", None  # its speed: python -m regen_bench.bench report


def test_every_table_and_figure_exists_and_is_nonempty(report):
    _, out, _ = report
    expected = [out / "tables" / f"{t}.{ext}" for t in TABLES for ext in ("csv", "md", "tex")]
    expected += [out / "figures" / f"{f}.{ext}" for f in FIGURES for ext in ("png", "pdf")]
    expected += [out / "animations" / f"{m}_{s}.gif" for m, s in CONFIGS]
    expected += [out / "tables" / "confusion.csv", out / "index.md", out / "index.html"]
    missing = [str(p.relative_to(out)) for p in expected if not p.is_file() or p.stat().st_size == 0]
    assert not missing


def test_index_links_every_file(report):
    _, out, _ = report
    md = (out / "index.md").read_text()
    links = set(re.findall(r"\]\(([^)]+)\)", md))
    assert all((out / link).is_file() for link in links)
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {"index.md", "index.html",
                                                                                   ".regen-report"}
    assert files <= links, files - links
    html = (out / "index.html").read_text()
    # every image is shown: embedded (base64) up to the size budget, linked after it
    pngs = html.count("data:image/png;base64,") + len(re.findall(r'<img [^>]*src="[^"]+\.png"', html))
    gifs = html.count("data:image/gif;base64,") + len(re.findall(r'<img [^>]*src="[^"]+\.gif"', html))
    assert pngs == len(FIGURES) and gifs == len(CONFIGS)
    assert html.count("data:image/png;base64,") >= 1
    assert len(html.encode()) < 2_000_000
    # + the leaderboard (test_methods_cells.py), the findings table and its summary (test_report_findings.py)
    assert html.count("<table>") == len(TABLES) + 3


def test_every_configuration_in_every_table(report):
    _, out, _ = report
    for name in TABLES:
        frame = pd.read_csv(out / "tables" / f"{name}.csv", keep_default_na=False)
        pairs = set(zip(frame["model"], frame["segmentation"]))
        md = (out / "tables" / f"{name}.md").read_text()
        tex = (out / "tables" / f"{name}.tex").read_text()
        for model, seg in CONFIGS + [FAILED]:
            assert (model, seg) in pairs, (name, model, seg)
            row = rf"\|\s*{re.escape(model_label(model))}\s*\|\s*{re.escape(segmentation_label(seg))}\s*\|"
            assert re.search(row, md), (name, model, seg)
            assert model_label(model).replace("_", r"\_") in tex


def test_failed_cell_is_shown_as_failed(report):
    _, out, _ = report
    for name in ("table_4_3", "table_4_4", "table_A_1"):
        frame = pd.read_csv(out / "tables" / f"{name}.csv", keep_default_na=False)
        row = frame[frame["model"] == FAILED[0]]
        assert row["status"].iloc[0].startswith("failed: RuntimeError")
        assert "failed: RuntimeError: loss became NaN" in (out / "tables" / f"{name}.md").read_text()
        assert r"\multicolumn" in (out / "tables" / f"{name}.tex").read_text()


def test_table_values_bold_and_rounding(report):
    root, out, _ = report
    t43 = pd.read_csv(out / "tables" / "table_4_3.csv", keep_default_na=False)
    done = t43[t43["status"] == "done"]
    base = done[done["model"].isin(["majority", "linear"])]
    done = done[~done["model"].isin(["majority", "linear"])]
    assert (done["n_seeds"] == 2).all()
    # one majority and one linear row per segmentation, one seed (they do not depend on it), never bold
    assert sorted(zip(base["model"], base["segmentation"])) == sorted(
        (m, s) for m in ("majority", "linear") for s in ("seg", "segw", "noseg"))
    assert (base["n_seeds"] == 1).all()
    best = pd.to_numeric(done["cel_mean"]).min()
    md = (out / "tables" / "table_4_3.md").read_text()
    assert f"**{best:.5f} ± " in md
    best_acc = pd.to_numeric(done["accuracy_mean"]).max()
    assert f"**{best_acc:.5f} ± " in md
    assert rf"\textbf{{{best:.5f} $\pm$" in (out / "tables" / "table_4_3.tex").read_text()
    # every number has 5 decimals
    numbers = re.findall(r"\d+\.\d+", md.split("\n\n", 1)[1])
    assert numbers and all(len(n.split(".")[1]) == 5 for n in numbers)
    # cl has no reconstruction: NaN MSE shown as "-"
    assert (pd.to_numeric(done.loc[done["model"] == "cl", "mse_mean"]).isna()).all()
    # the mean is the mean over seeds of metrics.csv
    metrics = pd.read_csv(root / "results" / "ablation" / "model=cl,segmentation=seg" / "metrics.csv")
    cel = metrics[(metrics["metric"] == "cel") & (metrics["classification"] == "nn")]["value"].mean()
    got = done[(done["model"] == "cl") & (done["segmentation"] == "seg")]["cel_mean"].iloc[0]
    assert abs(float(got) - cel) < 1e-5


def test_table_order_follows_the_thesis(report):
    _, out, _ = report
    frame = pd.read_csv(out / "tables" / "table_4_4.csv", keep_default_na=False)
    baselines = [(m, s) for m in ("hold", "class_mean") for s in ("seg", "segw", "noseg")]
    assert list(zip(frame["model"], frame["segmentation"])) == CONFIGS + [FAILED] + baselines


def test_table_a1_has_domains_and_params(report):
    _, out, _ = report
    frame = pd.read_csv(out / "tables" / "table_A_1.csv", keep_default_na=False)
    domain = frame[frame["model"] == "search domain"].iloc[0]
    assert domain["latent_dim"] == "{5, ..., 20}" and domain["lam"] == "[0, 10]"
    assert "(log)" in domain["lr"]
    rwae_cl = frame[(frame["model"] == "rwae_cl") & (frame["segmentation"] == "seg")]
    assert set(rwae_cl["role"]) == {"rwae", "classifier"}


def test_confusion_rows_sum_to_one(report):
    _, out, _ = report
    frame = pd.read_csv(out / "tables" / "confusion.csv")
    sums = frame.groupby(["model", "segmentation", "true"])["value"].sum()
    assert np.allclose(sums.to_numpy(), 1.0, atol=1e-9)
    sizes = frame.groupby(["model", "segmentation"]).size()
    assert sizes[("mtl_rwae", "seg")] == 49 and sizes[("cl", "noseg")] == 16


def test_tables_are_byte_identical_across_runs(report, tmp_path):
    root, out, _ = report
    assert main([str(root / "results"), "--out", str(tmp_path), "--tables-only"]) == 0
    for path in sorted((out / "tables").iterdir()):
        assert path.read_bytes() == (tmp_path / "tables" / path.name).read_bytes(), path.name


def test_gifs_are_small_animations(report):
    from PIL import Image

    _, out, _ = report
    with Image.open(out / "animations" / "mtl_rwae_seg.gif") as gif:
        assert 2 <= gif.n_frames <= 6
    assert all(p.stat().st_size < 300_000 for p in (out / "animations").iterdir())


def test_thesis_values_are_as_printed():
    from regen_bench.reporting.tables import load_thesis_values

    thesis = load_thesis_values()
    assert list(thesis.columns) == ["table", "model", "segmentation", "classification", "metric",
                                    "value", "source"]
    assert len(thesis[thesis["table"] == "4.4"]) == 36
    row = thesis[(thesis["model"] == "cl") & (thesis["segmentation"] == "seg")
                 & (thesis["classification"] == "nn") & (thesis["metric"] == "bip_time_mean_s")]
    assert row["value"].iloc[0] == "0.512701"
    assert set(thesis["model"]) == {"mtl_rwae", "rwae_cl", "cl"}
    first = thesis.iloc[0]
    assert (first["value"], first["source"]) == ("1.23716", "Table 4.3 row MTL RWAE/Seg")


def test_table_44_has_the_baselines_and_the_ratio_to_holding_still(report):
    root, out, _ = report
    t44 = pd.read_csv(out / "tables" / "table_4_4.csv", keep_default_na=False)
    hold = t44[t44["model"] == "hold"]
    assert len(hold) == 3 and (pd.to_numeric(hold["nn_bip_mse_over_hold_mean"]) == 1.0).all()
    assert set(t44.loc[t44["model"] == "class_mean", "segmentation"]) == {"seg", "segw", "noseg"}
    metrics = pd.read_csv(root / "results" / "ablation" / "model=cl,segmentation=seg" / "metrics.csv")
    nn = metrics[metrics["classification"] == "nn"]
    ratio = (nn[nn["metric"] == "bip_mse"]["value"] / nn[nn["metric"] == "hold_mse"]["value"].iloc[0]).mean()
    row = t44[(t44["model"] == "cl") & (t44["segmentation"] == "seg")]
    assert float(row["nn_bip_mse_over_hold_mean"].iloc[0]) == pytest.approx(ratio, abs=1e-5)
    md = (out / "tables" / "table_4_4.md").read_text()
    assert "Hold start pose (baseline)" in md and "oracle timing" in md
    # the best per group is bold, among the configurations only (baselines never are)
    for line in md.splitlines():
        if "(baseline)" in line:
            assert "**" not in line
