"""Shared fixtures: a tiny labelled dataset (stand-in labels, tests only) and models."""

from __future__ import annotations

import os

import pytest

from tests.builders import tiny_dataset as tiny
from tests.builders import train_tiny

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "table-to-fridge"
    tiny(path, n_problems=10, k=12)
    return path


@pytest.fixture(scope="session")
def trained(tiny_dataset, tmp_path_factory):
    """Six epochs, enough for the loss to fall: for the slow training tests."""
    out = tmp_path_factory.mktemp("models") / "tiny.pt"
    return out, train_tiny(tiny_dataset, out, epochs=6)


@pytest.fixture(scope="session")
def loadable(tiny_dataset, tmp_path_factory):
    """One epoch of the same model: a checkpoint that loads and scores, which is all the
    service and round-trip tests need (seconds, where `trained` takes most of a minute)."""
    out = tmp_path_factory.mktemp("models") / "tiny.pt"
    return out, train_tiny(tiny_dataset, out, epochs=1)


@pytest.fixture(scope="session")
def members(tiny_dataset, loadable, tmp_path_factory):
    """`loadable` and a second one-epoch model from other draws on the same split, and a
    third on another split: an ensemble's members, and one that is not."""
    folder = tmp_path_factory.mktemp("members")
    train_tiny(tiny_dataset, folder / "seed1.pt", epochs=1, seed=1, split_seed=0)
    train_tiny(tiny_dataset, folder / "split2.pt", epochs=1, seed=2)
    return loadable[0], folder / "seed1.pt", folder / "split2.pt"
