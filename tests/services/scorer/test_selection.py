"""Which epoch a training run keeps, its metric averaged over the epochs around it."""

from __future__ import annotations

import pytest

from services.scorer.selection import EpochSelection

# The selected metric by epoch (larger is better): a fluke at the second epoch between
# worse ones, then a steady rise.
FLUKE = [0.2, 0.9, 0.3, 0.6, 0.7, 0.65]


def kept(window: int, values: list[float]) -> list[str]:
    """What `add` and `finish` hand back, in order: each a new best, by its epoch."""
    selection: EpochSelection[str] = EpochSelection(window)
    won = [selection.add((v,), f"epoch {i + 1}") for i, v in enumerate(values)]
    return [w for w in [*won, selection.finish()] if w is not None]


def test_each_epoch_alone_keeps_the_fluke():
    assert kept(1, FLUKE) == ["epoch 1", "epoch 2"]


def test_a_window_keeps_where_training_is():
    # means over each epoch's neighbours (the run's ends have one): 0.55, 0.47, 0.6, 0.53,
    # 0.65, 0.675
    assert kept(3, FLUKE) == ["epoch 1", "epoch 3", "epoch 5", "epoch 6"]
    # 0.47 (of 3), 0.5 (of 4), 0.54, 0.63, 0.56 (of 4), 0.65 (of 3)
    assert kept(5, FLUKE) == ["epoch 1", "epoch 2", "epoch 3", "epoch 4", "epoch 6"]


def test_an_epoch_is_decided_when_its_window_is_in():
    selection: EpochSelection[int] = EpochSelection(3)
    assert selection.add((0.5,), 1) is None  # its window needs epoch 2
    assert selection.add((0.4,), 2) == 1
    assert selection.add((0.3,), 3) is None  # epoch 2: 0.4, worse than 0.45
    assert selection.finish() is None  # epoch 3: 0.35
    assert selection.best[0] == pytest.approx(0.45)


def test_the_epochs_own_key_breaks_a_tie_of_means():
    selection: EpochSelection[int] = EpochSelection(3)
    selection.add((0.5, 1.0), 1)
    selection.add((0.5, 2.0), 2)
    assert selection.finish() == 2


@pytest.mark.parametrize("window", [0, 2, -1])
def test_a_window_is_odd_and_positive(window):
    with pytest.raises(ValueError, match="select_window"):
        EpochSelection(window)
