"""An ensemble of trained models (`pigi ensemble`): one checkpoint whose score is the mean
of its members' logits, measured on the members' shared validation problems; members of
another config or another split are refused, naming the field."""

from __future__ import annotations

import json
import math

import pytest

from services.cli.main import main
from services.scorer.checkpoint import load_model, read_checkpoint, save_checkpoint, save_ensemble
from services.scorer.data import read_records
from services.scorer.ensemble import PigiEnsemble
from services.scorer.inference import LocalImages, Scorer
from services.scorer.model import PigiConfig, PigiNet
from shared.schemas import TaskPlan


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


def test_an_ensemble_scores_the_mean_of_its_members_logits(members, tiny_dataset, tmp_path):
    first, second, _ = members
    save_ensemble(tmp_path / "ens.pt", [first, second])
    ensemble, blob = load_model(tmp_path / "ens.pt")
    assert isinstance(ensemble, PigiEnsemble) and len(ensemble.members) == 2
    assert [r["path"] for r in blob["progress"]["members"]] == [str(first), str(second)]
    record = read_records(tiny_dataset)[0]
    plans = [TaskPlan.parse(p.plan) for p in record.plans]
    crops = LocalImages(ensemble.config.crop_size).crops(record.problem)
    members_ = [load_model(path)[0] for path in (first, second)]
    alone = [Scorer(model=m, device="cpu").score(record.problem, plans, crops) for m in members_]
    assert alone[0] != alone[1]  # other draws, other models
    # each member's own calibration undone: the ensemble averages the networks' logits
    raw = [
        [(_logit(p) - m.calibration.bias) / m.calibration.scale for p in scores]
        for m, scores in zip(members_, alone, strict=True)
    ]
    assert all(m.calibration.fitted for m in members_) and not ensemble.calibration.fitted
    both = Scorer(model=ensemble, device="cpu").score(record.problem, plans, crops)
    for a, b, e in zip(*raw, both, strict=True):
        assert math.isclose(_logit(e), (a + b) / 2, abs_tol=1e-3)
    # prepared ahead (the planner's path: each member's objects encoded once) alike
    prepared = Scorer(model=ensemble, device="cpu")
    prepared.prepare(record.problem)
    again = prepared.score(record.problem, plans)
    assert all(math.isclose(x, y, abs_tol=1e-5) for x, y in zip(again, both, strict=True))


def test_members_of_another_config_or_an_ensemble_are_refused(members, tmp_path):
    first, second, _ = members
    config = PigiConfig(**{**read_checkpoint(first)["config"], "d_model": 16, "d_ff": 32})
    save_checkpoint(tmp_path / "other.pt", PigiNet(config), {})
    with pytest.raises(ValueError, match=r"members: .*other\.pt has another config"):
        save_ensemble(tmp_path / "x.pt", [first, tmp_path / "other.pt"])
    with pytest.raises(ValueError, match="at least two"):
        save_ensemble(tmp_path / "x.pt", [first])
    save_ensemble(tmp_path / "ens.pt", [first, second])
    with pytest.raises(ValueError, match="ensemble already"):
        save_ensemble(tmp_path / "x.pt", [tmp_path / "ens.pt", first])


def test_the_command_measures_the_ensemble_on_the_shared_validation_problems(
    members, tmp_path, capsys
):
    first, second, _ = members
    out = tmp_path / "ens.pt"
    assert (
        main(["ensemble", "--member", str(first), "--member", str(second), "--out", str(out)]) == 0
    )
    printed = json.loads(capsys.readouterr().out)
    assert printed["members"] == 2 and {"top1", "auroc", "accuracy"} <= set(printed["val"])
    blob = read_checkpoint(out)
    assert blob["progress"]["metrics"]["auroc"] == printed["val"]["auroc"]
    # its own calibration, fitted on the members' training problems
    assert blob["calibration"]["scale"] == printed["calibration"]["scale"]
    assert (
        blob["calibration"]["problems"] == read_checkpoint(first)["progress"]["train"]["problems"]
    )
    # on the members' own validation problems: the plans theirs were measured on
    assert printed["val"]["n"] == read_checkpoint(first)["progress"]["val"]["plans"]


@pytest.mark.parametrize("bad", ["missing", "not a checkpoint", "other split"])
def test_bad_members_are_one_line_errors(members, tmp_path, capsys, bad):
    first, _, other_split = members
    junk = tmp_path / "junk.pt"
    junk.write_text("not torch")
    member = {
        "missing": tmp_path / "none.pt",
        "not a checkpoint": junk,
        "other split": other_split,
    }[bad]
    argv = [
        "ensemble",
        "--member",
        str(first),
        "--member",
        str(member),
        "--out",
        str(tmp_path / "e.pt"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pigi ensemble: error:") and len(err.splitlines()) == 1
    assert "--member" in err or "checkpoint" in err
