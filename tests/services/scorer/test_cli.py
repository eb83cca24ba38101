"""The `train` subcommand hook trains from a dataset dir and writes a checkpoint."""

from __future__ import annotations

import argparse

import pytest

from services.scorer.checkpoint import read_checkpoint
from services.scorer.cli import add_train_parser, load_scorer


@pytest.mark.slow  # trains a model
def test_train_subcommand(tiny_dataset, tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="pigi")
    add_train_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "m.pt"
    args = parser.parse_args(
        [
            "train",
            "--dataset",
            str(tiny_dataset),
            "--out",
            str(out),
            "--epochs",
            "1",
            "--d-model",
            "16",
            "--layers",
            "2",
            "--d-ff",
            "32",
            "--dropout",
            "0",
            "--no-images",
            "--no-values",
            "--quiet",
            "--device",
            "cpu",
        ]
    )
    args.run(args)
    blob = read_checkpoint(out)
    assert blob["config"]["use_images"] is False and blob["config"]["use_values"] is False
    assert (blob["config"]["n_layer"], blob["config"]["d_ff"], blob["config"]["dropout"]) == (
        2,
        32,
        0.0,
    )
    assert '"best_epoch": 1' in capsys.readouterr().out
    assert load_scorer(str(out)).name == "pigi"


def _refused_and_kept(capsys, flag: str, bad: tuple[str, ...], good: str):
    """`pigi train` refuses each of `bad` for `flag` (exit 2, naming it); returns `good` parsed."""
    parser = argparse.ArgumentParser(prog="pigi")
    add_train_parser(parser.add_subparsers(dest="command"))
    base = ["train", "--dataset", "d", "--out", "m.pt", flag]
    for value in bad:
        with pytest.raises(SystemExit) as done:
            parser.parse_args([*base, value])
        assert done.value.code == 2 and flag in capsys.readouterr().err
    return parser.parse_args([*base, good])


def test_train_refuses_a_cost_power_that_is_not_a_finite_non_negative_number(capsys):
    args = _refused_and_kept(capsys, "--cost-power", ("-1", "nan", "inf", "lots"), "1.5")
    assert args.cost_power == 1.5


def test_train_refuses_an_ema_decay_outside_zero_to_one(capsys):
    bad = ("0", "1", "-0.5", "1.5", "nan", "lots")
    assert _refused_and_kept(capsys, "--ema", bad, "0.998").ema == 0.998


def test_train_refuses_layers_and_dropout_out_of_range(capsys):
    assert _refused_and_kept(capsys, "--layers", ("0", "-2", "two"), "5").layers == 5
    assert _refused_and_kept(capsys, "--d-ff", ("0",), "512").d_ff == 512
    assert _refused_and_kept(capsys, "--dropout", ("-0.1", "1.5", "nan"), "0").dropout == 0.0


def test_the_planners_in_process_scorer_takes_one_torch_thread(loadable):
    """A planner process scores between K* and refinement on a machine its fellow workers
    share: torch's pool of a thread per core would take their cores."""
    import torch

    path, _ = loadable
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        load_scorer(str(path), threads=None)
        assert torch.get_num_threads() == 2  # None: as torch was
        assert load_scorer(str(path)).name == "pigi"
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_train_refuses_a_selection_window_that_is_not_odd_and_positive(capsys):
    bad = ("0", "2", "-3", "1.5", "lots")
    assert _refused_and_kept(capsys, "--select-window", bad, "5").select_window == 5
