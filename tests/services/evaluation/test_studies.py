"""Model studies on a tiny dataset: each ablation trains its variant, leave-one-asset-out
keeps the held-out asset's problems out of training, both resume, both draw their figure."""

from __future__ import annotations

import json
import os

import pytest

from services.cli.main import main
from services.evaluation import ablations, generalisation, study
from services.evaluation.study import Budget, Study
from services.scorer.checkpoint import read_checkpoint
from services.scorer.data import examples_from_records, read_records
from tests.builders import tiny_dataset as tiny

os.environ.setdefault("HF_HUB_OFFLINE", "1")

SMALL = {"d_model": 32, "d_ff": 64, "cnn_channels": (8, 16, 16, 16), "dropout": 0.0}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "table-to-fridge"
    tiny(path, n_problems=10, k=12)
    return path


def _study(dataset, tmp_path) -> Study:
    budget = Budget(epochs=1, max_minutes=None, max_len=32, irrelevant_per_problem=None,
                    model=SMALL)  # fmt: skip
    return Study((str(dataset),), tmp_path / "results", tmp_path / "models", budget, False)


@pytest.mark.slow  # trains models
def test_ablations_train_each_variant_and_resume(dataset, tmp_path, monkeypatch):
    s = _study(dataset, tmp_path)
    rows = ablations.run_ablations(s, ["full", "no-init"])
    assert [r["name"] for r in rows] == ["full", "no-init"]
    assert (s.out / "ablations.png").stat().st_size > 0
    assert read_checkpoint(rows[0]["checkpoint"])["config"]["use_init"] is True
    assert read_checkpoint(rows[1]["checkpoint"])["config"]["use_init"] is False
    for r in rows:
        assert 0.0 <= r["val"]["accuracy"] <= 1.0 and r["epochs_run"] == 1
    stored = json.loads((s.out / "ablations.json").read_text())
    assert stored["signature"]["budget"]["epochs"] == 1

    def no_training(*args, **kwargs):
        raise AssertionError("a finished row was trained again")

    monkeypatch.setattr(ablations, "train_one", no_training)
    again = ablations.run_ablations(s, ["full", "no-init"])
    assert again == rows
    assert "| no-init |" in ablations.table(again)


@pytest.mark.slow  # trains models
def test_a_new_budget_trains_again(dataset, tmp_path):
    s = _study(dataset, tmp_path)
    ablations.run_ablations(s, ["no-values"])
    other = Study(s.datasets, s.out, s.checkpoints, Budget(**{**vars(s.budget), "seed": 1}),
                  False)  # fmt: skip
    assert not study.Rows(s.out / "ablations.json", other.signature()).done("no-values")


def test_rows_made_on_other_labels_are_not_resumed(dataset, tmp_path):
    """A recheck pass rewrites a dataset's labels in place: the study's rows made before it
    are trained again, and rows on the same labels resume."""
    import shutil

    from services.planner.dataset import store

    copy = tmp_path / "table-to-fridge"
    shutil.copytree(dataset, copy)
    records = read_records(copy)
    store.rewrite(copy, records)  # as a recheck pass writes it
    s = _study(copy, tmp_path)
    study.Rows(s.out / "ablations.json", s.signature()).put({"name": "full"})
    store.rewrite(copy, records)  # the same labels written again: the same bytes
    assert study.Rows(s.out / "ablations.json", s.signature()).done("full")
    records[0].plans[0].label = 1 - (records[0].plans[0].label or 0)
    store.rewrite(copy, records)
    assert not study.Rows(s.out / "ablations.json", s.signature()).done("full")


def test_goal_assets_name_the_goal_food_and_fridge(dataset):
    ex = examples_from_records(read_records(dataset))
    problem = ex[0].problem
    assets = generalisation.goal_assets(problem)
    bodies = {b.name: b for b in problem.scene.bodies}
    food = problem.goal[0].args[0]
    assert bodies[food].asset.id in assets
    kinds = generalisation.asset_kinds(ex)
    assert {str(kinds[a]) for a in assets} <= {"food", "fridge"}
    chosen = generalisation.most_common(ex, per_kind=1)
    assert [str(kinds[a]) for a in chosen] == ["food", "fridge"]


@pytest.mark.slow  # trains models
def test_leave_one_asset_out_holds_the_asset_out(dataset, tmp_path):
    s = _study(dataset, tmp_path)
    ex = examples_from_records(read_records(dataset))
    asset = generalisation.most_common(ex, per_kind=1)[0]
    held = sum(asset in generalisation.goal_assets(e.problem) for e in ex)
    (row,) = generalisation.run_generalisation(s, [asset])
    assert row["held_out_problems"] == held
    # the model trained on the others only: its split (train + validation) excludes them
    blob = read_checkpoint(row["checkpoint"])
    split = blob["progress"]["train"]["problems"] + blob["progress"]["val"]["problems"]
    assert split == len(ex) - held
    assert row["held_out"]["n"] == sum(
        len(e.plans) for e in ex if asset in generalisation.goal_assets(e.problem)
    )
    assert (s.out / "generalisation.png").stat().st_size > 0


def test_cli_rejects_unknown_names(dataset, tmp_path, capsys):
    out = str(tmp_path / "r")
    assert main(["evaluate-ablations", "--dataset", str(dataset), "--out", out,
                 "--variants", "no-wheels"]) != 0  # fmt: skip
    assert "--variants: unknown ablation 'no-wheels'" in capsys.readouterr().err
    assert main(["evaluate-generalisation", "--dataset", str(dataset), "--out", out,
                 "--assets", "unicorn", "--epochs", "1", "--quiet"]) != 0  # fmt: skip
    assert "--assets: 'unicorn'" in capsys.readouterr().err
    assert main(["evaluate-ablations", "--dataset", str(tmp_path / "none")]) != 0
    assert "no problems.jsonl.gz" in capsys.readouterr().err


def test_the_studies_train_with_the_shipped_models_switches(dataset):
    """Every model of a study gets the shipped recipe's model switches; a switch left off
    stays out of the budget, so rows made before it existed are reused on resume."""
    import argparse

    from services.evaluation.studies_cli import _study as study_of
    from services.evaluation.studies_cli import add_study_parsers

    parser = argparse.ArgumentParser()
    add_study_parsers(parser.add_subparsers())
    base = ["evaluate-ablations", "--dataset", str(dataset), "--door-poses", "--plan-values"]
    with_it = study_of(parser.parse_args([*base, "--context-once"])).budget.model
    without = study_of(parser.parse_args(base)).budget.model
    assert with_it == {"door_poses": True, "plan_values": True, "context_once": True}
    assert without == {"door_poses": True, "plan_values": True}
    balanced = study_of(parser.parse_args([*base, "--balance-datasets"]))
    plain = study_of(parser.parse_args(base))
    assert balanced.budget.train_config([str(dataset)], dataset, {}, False).balance_datasets
    assert not plain.budget.train_config([str(dataset)], dataset, {}, False).balance_datasets
    assert "balance_datasets" not in plain.signature()["budget"]
    assert balanced.signature()["budget"]["balance_datasets"] is True
    # models are calibrated as pigi train's, so rows made before calibration do not resume
    assert plain.budget.train_config([str(dataset)], dataset, {}, False).calibrate
    assert plain.signature()["budget"]["calibrate"] is True
    uncalibrated = study_of(parser.parse_args([*base, "--no-calibrate"]))
    assert "calibrate" not in uncalibrated.signature()["budget"]  # rows from before it resume


def test_the_studies_train_with_the_causal_plan_and_the_step_loss_when_asked(dataset, capsys):
    import argparse

    from services.evaluation.studies_cli import _study as study_of
    from services.evaluation.studies_cli import add_study_parsers

    parser = argparse.ArgumentParser()
    add_study_parsers(parser.add_subparsers())
    base = ["evaluate-ablations", "--dataset", str(dataset), "--context-once"]
    shipped = study_of(parser.parse_args([*base, "--plan-causal", "--step-loss", "1"]))
    plain = study_of(parser.parse_args(base))
    assert shipped.budget.model == {"door_poses": False, "plan_values": False,
                                    "context_once": True, "plan_causal": True}  # fmt: skip
    assert shipped.budget.train_config([str(dataset)], dataset, {}, False).step_weight == 1.0
    assert shipped.signature()["budget"]["step_weight"] == 1.0
    assert "step_weight" not in plain.signature()["budget"]  # rows from before it resume
    assert "plan_causal" not in plain.budget.model
    with pytest.raises(SystemExit):
        parser.parse_args([*base, "--step-loss", "-1"])
    assert "--step-loss" in capsys.readouterr().err
