"""Smoke test of ``python -m regen_bench.bench train`` (tiny sizes)."""

import csv
import json

import pytest
import torch

from regen_bench.bench import train as bench_train

torch.set_num_threads(1)


def test_bench_train_writes_csv_and_json(tmp_path, capsys):
    rc = bench_train.main(["--repeats", "1", "--steps", "5", "--batch", "8", "--dofs", "6",
                           "--latent", "3", "--hidden", "8", "--epoch-seqs", "16", "--members", "3",
                           "--out", str(tmp_path), "--json"])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)["train"]
    assert [(r["model"], r["members"]) for r in rows] == [
        (k, m) for k in ("rwae", "mtl_rwae", "classifier") for m in (1, 3)]
    for r in rows:
        assert set(r) == {"model", "members", "batch", "steps", "dofs", "latent", "ms_per_step",
                          "ms_per_member_step", "ms_per_epoch"}
        assert r["ms_per_step"] > 0
        assert r["ms_per_member_step"] == pytest.approx(r["ms_per_step"] / r["members"], abs=1e-3)
        assert (r["ms_per_epoch"] is None) == (r["members"] > 1)
    with open(tmp_path / "train.csv") as f:
        assert len(list(csv.DictReader(f))) == 6


def test_naive_and_fast_variants_agree_on_the_loss_without_randomness():
    # eval mode + eps = 0: the per-step baseline computes the same loss as the model
    step_model, _ = bench_train._build("mtl_rwae", 6, 3, 8, "default")
    step_model.eval()
    x, mask, y = bench_train._make_batch(5, 7, 6)
    gen = torch.Generator().manual_seed(0)
    fast, _ = step_model.compute_loss_tm(x, mask, y, sample=False, prior_eps_generator=gen)
    # the naive loss draws its own eps; compare only the deterministic terms
    torch.manual_seed(0)
    with torch.no_grad():
        naive = bench_train._naive_loss(step_model, x, mask, y)
    for k in ("recon", "cel"):
        torch.testing.assert_close(naive[k], fast[k], atol=1e-5, rtol=1e-5)


def test_bench_nets_table_puts_the_linear_baseline_beside_each_variant(tmp_path):
    import json

    import pandas as pd

    from regen_bench.bench.nets import collect_table, format_table

    runs = [("synthetic-displacement-search-s0", 0.8, 0.7), ("synthetic-displacement-search-s1", 0.6, 0.7),
            ("synthetic-displacement-search-w10-s0", 0.75, 0.7)]  # model.cls_weight=10
    for seed, (sweep, nn, linear) in enumerate(runs):
        cell = tmp_path / "results" / sweep / "cl-noseg"
        cell.mkdir(parents=True)
        rows = [("4.3", c, "accuracy", v) for c, v in (("nn", nn), ("linear", linear), ("majority", 0.3))]
        rows.append(("4.4", "nn", "accuracy", 9.0))  # another table's row is not read
        pd.DataFrame(rows, columns=["table", "classification", "metric", "value"]).to_csv(cell / "metrics.csv")
        (cell / "record.json").write_text(json.dumps({"refit_epochs": {"classifier": {"epochs": 5 + seed}}}))
    frame = collect_table(tmp_path)
    assert frame[["input", "refit", "cls_weight", "seed", "epochs"]].values.tolist() == [
        ["displacement", "search", 1.0, 0, 5], ["displacement", "search", 1.0, 1, 6],
        ["displacement", "search", 10.0, 0, 7]]
    lines = format_table(frame).splitlines()
    assert lines[-2:] == ["| synthetic | cl-noseg | displacement | search | 1 | 0,1 | 5/6 | 0.700 ± 0.141 | "
                          "0.700 ± 0.000 | 0.300 ± 0.000 | 1/2 |",
                          "| synthetic | cl-noseg | displacement | search | 10 | 0 | 7 | 0.750 | 0.700 | 0.300 | 1/1 |"]
