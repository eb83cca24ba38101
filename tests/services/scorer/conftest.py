"""Shared fixtures: a tiny labelled dataset (stand-in labels, tests only) and a model."""

from __future__ import annotations

import os

import pytest

from tests.builders import tiny_dataset as tiny

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "table-to-fridge"
    tiny(path, n_problems=10, k=12)
    return path


@pytest.fixture(scope="session")
def trained(tiny_dataset, tmp_path_factory):
    from services.scorer.train import TrainConfig, train

    out = tmp_path_factory.mktemp("models") / "tiny.pt"
    cfg = TrainConfig(
        datasets=[str(tiny_dataset)],
        out=str(out),
        epochs=6,
        batch_problems=3,
        lr=2e-3,
        progress=False,
        device="cpu",
        model={"d_model": 32, "d_ff": 64, "cnn_channels": (8, 16, 16, 16), "dropout": 0.0},
    )
    progress = train(cfg)
    return out, progress
