"""Learning curves in the record and the report: every trial x fold and the refits, loss shares, Table A.1."""

import json

import matplotlib.pyplot as plt
import pandas as pd

from regen_bench.reporting.collect import load_results
from regen_bench.reporting.figures_learning import learning_curve_figure, learning_rows
from regen_bench.reporting.table_a1 import table_a1


def test_the_record_holds_every_trial_x_folds_curves_and_the_refits(smoke_sweep):
    tmp, _ = smoke_sweep
    for status in sorted((tmp / "results").glob("*/*/status.json")):
        cell = status.parent
        hist = pd.read_csv(cell / "history.csv")
        trials = pd.read_csv(cell / "trials.csv")
        record = json.loads((cell / "record.json").read_text())
        search = hist[hist["stage"] == "search"]
        for (role, trial), t in trials.groupby(["role", "trial"]):
            for fold in range(2):  # profile=smoke: 2 folds x 2 epochs, train and validation rows
                rows = search[(search["role"] == role) & (search["trial"] == trial) & (search["fold"] == fold)]
                assert sorted(rows["split"]) == ["train", "train", "val", "val"], (cell.name, role, trial, fold)
                val = rows[rows["split"] == "val"]
                assert int(val.loc[val["loss"].idxmin(), "epoch"]) == int(t[f"best_epoch_{fold}"].iloc[0])
        refit = hist[hist["stage"] == "refit"]
        for role, info in record["refit_epochs"].items():
            assert info["mode"] == "search"
            assert refit[refit["role"] == role].groupby("seed")["epoch"].count().eq(info["epochs"]).all()
        for role, shares in record["loss_shares"].items():
            for seed_shares in shares:
                for when in ("first", "last", "mean"):
                    assert abs(sum(seed_shares[when].values()) - 1.0) < 1e-9, seed_shares
                assert ("cel" in seed_shares["first"]) == (role == "mtl")


def test_learning_curve_figures_draw_new_and_old_records(smoke_sweep, smoke_report):
    results = load_results([smoke_sweep[0] / "results"])
    records = results.records.set_index("cell_id")
    for cid in records.index:
        rows = results.history[results.history["cell_id"] == cid]
        fig = learning_curve_figure(rows, records.loc[cid, "record"], cid)
        assert fig is not None and len([a for a in fig.axes if a.has_data()]) >= 1
        plt.close(fig)
        # a record written before the search rows: refits only, no stage column; still draws
        old = rows[rows["stage"] == "refit"].drop(columns=["stage", "trial", "fold"])
        assert set(learning_rows(old)["stage"]) == {"refit"}
        fig = learning_curve_figure(old, None, cid)
        assert fig is not None
        plt.close(fig)
    figures = {p.stem for p in (smoke_report / "figures").glob("fig_learning_*")}
    assert {f"fig_learning_{m}_{s}" for m in ("cl", "mtl_rwae", "rwae_cl") for s in ("seg", "segw", "noseg")} <= figures
    assert "fig_learning_cl_noseg" in (smoke_report / "index.html").read_text()


def test_table_a1_states_the_refit_epochs(smoke_sweep):
    results = load_results([smoke_sweep[0] / "results"])
    data = results.records["data"].iloc[0]
    table = table_a1(results.records, results.trials, results.configurations(data), data=data)
    column = "epochs (refit_epochs)"
    assert column in table.text.columns
    shown = table.text[column].iloc[1:]
    assert shown.str.fullmatch(r"[12] \(search\)").all(), shown.tolist()


def test_a_k_fold_history_draws_its_first_outer_fold_only():
    rows = []
    for outer in (0, 1, 2):
        for trial in (0, 1):
            for fold in (0, 1):
                for split in ("train", "val"):
                    rows += [{"cell": "c", "seed": None, "role": "classifier", "epoch": e, "split": split,
                              "loss": 1.0 / (e + 1 + outer), "stage": "search", "trial": trial, "fold": fold,
                              "outer_fold": outer} for e in range(3)]
        rows += [{"cell": "c", "seed": 0, "role": "classifier", "epoch": e, "split": "train", "loss": 1.0 / (e + 1),
                  "stage": "refit", "trial": None, "fold": None, "outer_fold": outer} for e in range(3)]
    fig = learning_curve_figure(pd.DataFrame(rows), {}, "CL (No Seg)")
    try:
        assert fig._suptitle.get_text() == "CL (No Seg) (outer fold 0 of 3)"
        ax = fig.axes[0]
        # outer fold 0: 2 trials x 2 inner folds x (train, val) curves + a best-epoch dot each, one refit
        assert len(ax.lines) == 2 * 2 * 2 + 2 * 2 + 1
    finally:
        plt.close(fig)
