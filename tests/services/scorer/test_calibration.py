"""The calibration that makes a model's scores odds: its fit, its file and its use."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from services.cli.main import main
from services.scorer import calibration
from services.scorer.calibration import IDENTITY, Calibration
from services.scorer.checkpoint import (
    load_model,
    read_checkpoint,
    save_checkpoint,
    write_checkpoint,
)
from services.scorer.data import read_records
from services.scorer.inference import LocalImages, Scorer
from shared.schemas import TaskPlan
from tests.builders import train_tiny


def _drawn(scale: float, bias: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Logits, and labels drawn as a model of that calibration says they fall."""
    rng = np.random.default_rng(seed)
    z = rng.normal(1.0, 3.0, n)
    p = 1.0 / (1.0 + np.exp(-(scale * z + bias)))
    return z, (rng.random(n) < p).astype(int)


def test_the_fit_finds_the_scale_and_bias_the_labels_were_drawn_with():
    z, y = _drawn(0.6, -2.0, 40_000, seed=3)
    fitted = calibration.fit(z, y, problems=7)
    assert fitted.scale == pytest.approx(0.6, abs=0.03)
    assert fitted.bias == pytest.approx(-2.0, abs=0.06)
    assert (fitted.problems, fitted.plans, fitted.fitted) == (7, 40_000, True)

    # the fit is the log-loss's least: every nearby calibration does worse
    def loss(c: Calibration) -> float:
        return calibration.log_loss(c.probabilities(torch.tensor(z)).numpy(), y)

    for d_scale, d_bias in ((0.05, 0), (-0.05, 0), (0, 0.1), (0, -0.1)):
        near = Calibration(fitted.scale + d_scale, fitted.bias + d_bias)
        assert loss(near) > loss(fitted)
    assert calibration.fit(z, y, problems=7) == fitted  # the plans alone decide it


def test_a_calibration_keeps_every_plans_order_and_the_identity_is_the_sigmoid():
    logits = torch.tensor([-3.0, -0.5, 0.2, 4.0])
    calibrated = Calibration(scale=0.5, bias=-1.5, problems=1, plans=4).probabilities(logits)
    assert torch.argsort(calibrated).tolist() == torch.argsort(logits).tolist()
    assert torch.allclose(IDENTITY.probabilities(logits), torch.sigmoid(logits))
    assert not IDENTITY.fitted


@pytest.mark.parametrize(
    ("z", "y", "field"),
    [
        ([0.1, 0.2], [1, 1], "labels"),
        ([0.1, 0.2], [0, 0], "labels"),
        ([0.1, 0.2, 0.3], [0, 1], "logits and labels"),
    ],
)
def test_a_fit_without_both_outcomes_or_with_mismatched_plans_is_refused(z, y, field):
    with pytest.raises(ValueError, match=field):
        calibration.fit(np.array(z), np.array(y), problems=1)


def test_a_fitted_calibration_travels_in_the_checkpoint_and_scores_with_it(
    loadable, tiny_dataset, tmp_path
):
    path, _ = loadable
    model, _ = load_model(path)
    record = read_records(tiny_dataset)[0]
    plans = [TaskPlan.parse(p.plan) for p in record.plans]
    crops = LocalImages(model.config.crop_size).crops(record.problem)
    model.calibration = IDENTITY
    plain = Scorer(model=model, device="cpu").score(record.problem, plans, crops)
    fitted = Calibration(scale=0.5, bias=-1.0, problems=3, plans=30)
    model.calibration = fitted
    save_checkpoint(tmp_path / "fitted.pt", model, {})
    again, blob = load_model(tmp_path / "fitted.pt")
    assert again.calibration == fitted and blob["calibration"]["bias"] == -1.0
    scores = Scorer(model=again, device="cpu").score(record.problem, plans, crops)
    for p, q in zip(plain, scores, strict=True):
        z = math.log(p / (1 - p))
        assert q == pytest.approx(1 / (1 + math.exp(-(0.5 * z - 1.0))), abs=1e-5)
    # a file without one scores with the plain sigmoid
    model.calibration = IDENTITY
    save_checkpoint(tmp_path / "plain.pt", model, {})
    assert "calibration" not in read_checkpoint(tmp_path / "plain.pt")
    assert load_model(tmp_path / "plain.pt")[0].calibration == IDENTITY


def test_training_fits_the_kept_models_calibration_on_its_training_problems(
    tiny_dataset, tmp_path, capsys
):
    progress = train_tiny(tiny_dataset, tmp_path / "cal.pt", epochs=1)
    blob = read_checkpoint(tmp_path / "cal.pt")
    record = progress["calibration"]
    assert blob["calibration"] == {k: record[k] for k in ("scale", "bias", "problems", "plans")}
    assert record["problems"] == progress["train"]["problems"]
    assert record["plans"] == progress["train"]["plans"]
    # validation's metrics are the calibrated model's
    assert progress["metrics"]["accuracy"] == record["validation"]["after"]["accuracy"]
    # the command fits a saved model as training did: the same weights, the same problems
    out = tmp_path / "refit.pt"
    assert main(["calibrate", "--model", str(tmp_path / "cal.pt"), "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["calibration"]["scale"] == pytest.approx(record["scale"], rel=1e-6)
    assert printed["calibration"]["bias"] == pytest.approx(record["bias"], rel=1e-6)
    refit = read_checkpoint(out)
    assert all(torch.equal(refit["model"][k], v) for k, v in blob["model"].items())
    assert refit["progress"]["metrics"]["accuracy"] == pytest.approx(
        progress["metrics"]["accuracy"]
    )


def test_without_calibration_training_leaves_the_sigmoid(tiny_dataset, tmp_path):
    progress = train_tiny(tiny_dataset, tmp_path / "plain.pt", epochs=1, calibrate=False)
    assert "calibration" not in progress
    assert "calibration" not in read_checkpoint(tmp_path / "plain.pt")
    assert load_model(tmp_path / "plain.pt")[0].calibration == IDENTITY


def test_the_command_refuses_a_missing_file_or_one_without_its_training_record(
    loadable, tmp_path, capsys
):
    assert main(["calibrate", "--model", str(tmp_path / "none.pt")]) != 0
    assert "--model" in capsys.readouterr().err
    (tmp_path / "text.pt").write_text("not a checkpoint")
    assert main(["calibrate", "--model", str(tmp_path / "text.pt")]) != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("pigi calibrate: error: --model:") and len(err.splitlines()) == 1
    model, _ = load_model(loadable[0])
    save_checkpoint(tmp_path / "bare.pt", model, {})
    assert main(["calibrate", "--model", str(tmp_path / "bare.pt")]) != 0
    err = capsys.readouterr().err.strip()
    assert "--model" in err and "training record" in err and len(err.splitlines()) == 1
    # trained on a dataset that is gone
    blob = read_checkpoint(loadable[0])
    blob["progress"]["datasets"] = [str(tmp_path / "gone")]
    write_checkpoint(tmp_path / "moved.pt", blob)
    assert main(["calibrate", "--model", str(tmp_path / "moved.pt")]) != 0
    err = capsys.readouterr().err.strip()
    assert "--model" in err and "gone" in err and len(err.splitlines()) == 1
