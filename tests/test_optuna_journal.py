"""The Optuna journal of a sweep opens with Optuna's own storage API (what optuna-dashboard does):
each cell's search study is there under the stage key of record.json, and every trial of
trials.csv is a trial of that study with its fold scores and parameters as user attributes."""

import json

import optuna
import pandas as pd
import pytest
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend

SEARCH_STAGES = ("mtl", "rwae", "classifier")


def test_journal_holds_every_trial_with_its_fold_scores(smoke_sweep):
    tmp, _ = smoke_sweep
    journal = tmp / "sweeps" / "optuna" / "journal.log"
    storage = JournalStorage(JournalFileBackend(str(journal)))
    names = {s.study_name for s in optuna.get_all_study_summaries(storage)}
    cells = sorted(p.parent for p in (tmp / "results").glob("*/*/status.json"))
    assert len(cells) == 9
    checked = 0
    for cell_dir in cells:
        record = json.loads((cell_dir / "record.json").read_text())
        n_folds = record["config"]["profile"]["n_folds"]
        trials = pd.read_csv(cell_dir / "trials.csv")
        studies = {s["stage"]: s["key"] for s in record["stages"] if s["stage"] in SEARCH_STAGES}
        assert set(studies) == set(trials["role"]), cell_dir.name
        for role, name in studies.items():
            assert name in names, (cell_dir.name, role, name)
            study = optuna.load_study(study_name=name, storage=storage)
            by_index = {t.user_attrs["trial_index"]: t for t in study.trials
                        if "trial_index" in t.user_attrs and not t.user_attrs.get("yielded")}
            for _, row in trials[trials["role"] == role].iterrows():
                trial = by_index[int(row["trial"])]
                assert trial.state.name == row["state"]
                assert trial.value == pytest.approx(row["value"])
                for f in range(n_folds):
                    assert trial.user_attrs[f"fold_{f}"] == pytest.approx(row[f"fold_{f}"]), (name, f)
                for key, value in trial.user_attrs["params_json"].items():
                    assert value == pytest.approx(row[f"param_{key}"]), (name, key)
                    assert trial.params[key] == pytest.approx(value), (name, key)
                checked += 1
    assert checked >= 9 * 2
