"""CLI hooks for `pigi`: the `train` subcommand and an in-process scorer loader."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from services.cli.arguments import (
    non_negative,
    non_negative_float,
    odd_positive,
    open_unit_interval,
    positive,
    unit_interval,
)

if TYPE_CHECKING:
    from services.scorer.inference import Scorer


# torch's CPU threads in a planner process that scores in-process (`load_scorer`).
PLANNER_THREADS = 1


def load_scorer(
    model_path: str, renderer_url: str | None = None, threads: int | None = PLANNER_THREADS
) -> Scorer:
    """The PIGINet scorer (name "pigi") from a checkpoint, for the planner's process
    (`pigi plan --model PATH`, `pigi evaluate`, `pigi recheck`). torch is imported here, not
    with the CLI: commands without a model start quickly.

    With `threads` torch threads (None: torch's default, one per core). A planner process
    scores between task planning and refinement, and it shares the machine with other
    workers: torch's pool of one thread per core takes the cores the refinement of this and
    the other processes needs (measured with two evaluation workers on two cores: every
    planner's time 16% less with one thread, PIGI's scoring less than half;
    docs/model.md, twenty-first look). The scorer service keeps torch's default."""
    import torch

    from services.scorer.inference import load_scorer as load

    if threads is not None:
        torch.set_num_threads(threads)
    return load(model_path, renderer_url=renderer_url)


def _train(args: argparse.Namespace) -> None:
    from pathlib import Path

    from services.scorer.train import TrainConfig, train

    for ds in args.dataset:
        if not (Path(ds) / "problems.jsonl.gz").exists():
            raise ValueError(f"--dataset {ds}: no problems.jsonl.gz there (run pigi generate)")
    model = {"d_model": args.d_model, "n_layer": args.layers, "d_ff": args.d_ff}
    if args.dropout is not None:
        model["dropout"] = args.dropout
    if args.no_images:
        model["use_images"] = False
    if args.no_init:
        model["use_init"] = False
    if args.no_values:
        model["use_values"] = False
    if args.part_parents:
        model["part_parents"] = True
    if args.object_ids:
        model["object_ids"] = True
    if args.door_poses:
        model["door_poses"] = True
    if args.shuts:
        model["shuts"] = True
    if args.sizes:
        model["sizes"] = True
    if args.clearances:
        model["clearances"] = True
    if args.plan_values:
        model["plan_values"] = True
    if args.context_once:
        model["context_once"] = True
    if args.plan_causal:
        model["plan_causal"] = True
    if args.plan_slots:
        model["plan_slots"] = True
    if args.context_slots:
        model["context_slots"] = True
    if args.max_len:
        model["max_len"] = args.max_len
    cfg = TrainConfig(
        datasets=list(args.dataset),
        out=args.out,
        epochs=args.epochs,
        batch_problems=args.batch_problems,
        lr=args.lr,
        seed=args.seed,
        split_seed=args.split_seed,
        device=args.device,
        max_minutes=args.max_minutes,
        progress=not args.quiet,
        augment=not args.no_augment,
        threads=args.threads,
        select=args.select,
        select_window=args.select_window,
        loss=args.loss,
        rank_weight=args.rank_weight,
        rank_sampled=args.rank_sampled,
        cost_power=args.cost_power,
        irrelevant_per_problem=args.irrelevant_per_problem,
        rank_unattempted=args.rank_unattempted,
        balance_datasets=args.balance_datasets,
        ema=args.ema,
        step_weight=args.step_loss,
        calibrate=not args.no_calibrate,
        model=model,
    )
    progress = train(cfg)
    best = progress.get("metrics", {})
    print(
        json.dumps(
            {
                "out": args.out,
                "best_epoch": progress.get("best_epoch"),
                "val": best,
                "val_by_dataset": progress.get("metrics_by_dataset"),
            },
            indent=1,
        )
    )


def add_train_parser(subparsers) -> argparse.ArgumentParser:
    """Add `train` to `pigi`'s subparsers; sets `run=` to the handler."""
    from services.scorer.loss_names import LOSSES
    from services.scorer.metrics import SELECTABLE

    p = subparsers.add_parser("train", help="train the PIGINet feasibility scorer")
    p.add_argument(
        "--dataset", action="append", required=True, help="dataset dir (repeat for several)"
    )
    p.add_argument("--out", required=True, help="checkpoint to write, e.g. models/x.pt")
    p.add_argument("--epochs", type=positive, default=30)
    p.add_argument("--batch-problems", type=positive, default=8, help="problems per batch")
    p.add_argument("--lr", type=float, default=5e-4)
    p.add_argument("--d-model", type=positive, default=128)
    p.add_argument("--layers", type=positive, default=3, help="transformer layers")
    p.add_argument("--d-ff", type=positive, default=256, help="each layer's feed-forward width")
    p.add_argument(
        "--dropout", type=unit_interval, help="the layers' dropout (default the model's, 0.1)"
    )
    p.add_argument(
        "--max-len", type=positive, help="max sequence length (the paper's 32 for Fridges)"
    )
    p.add_argument(
        "--select",
        choices=list(SELECTABLE),
        default="top1",
        help="validation metric that picks the kept checkpoint (default top1: the first "
        "plan the planner refines is feasible)",
    )
    p.add_argument(
        "--select-window",
        type=odd_positive,
        default=1,
        help="average the --select metric over this many epochs around each (odd; default "
        "1: each epoch alone), so a fluke epoch between worse ones is not the one kept",
    )
    p.add_argument(
        "--loss",
        choices=LOSSES,
        default="bce",
        help="bce per plan, a ranking loss over each problem's plans, or bce plus one",
    )
    p.add_argument(
        "--rank-weight",
        type=float,
        default=1.0,
        help="the ranking term's weight in bce+pairwise / bce+listwise",
    )
    p.add_argument(
        "--rank-sampled",
        action="store_true",
        help="leave the plans the opening check refuses (they cost the planner nothing) out "
        "of the ranking term",
    )
    p.add_argument(
        "--cost-power",
        type=non_negative_float,
        default=0.0,
        help="make the ranking term prefer the feasible plans that refine fastest: each "
        "counts (fastest seconds / its seconds) ** P (default 0: all feasible plans alike)",
    )
    p.add_argument(
        "--irrelevant-per-problem",
        type=non_negative,
        help="keep at most N 'irrelevant object' negatives per training problem (default all)",
    )
    p.add_argument(
        "--rank-unattempted",
        type=positive,
        help="each step, up to N of each training problem's unattempted plans (never "
        "refined, so unlabelled) join its ranking term below its feasible plans; the "
        "planner scores them all the same (default none; docs/model.md)",
    )
    p.add_argument(
        "--balance-datasets",
        action="store_true",
        help="each epoch, every --dataset's training problems as many times as the "
        "largest's (the smaller ones' drawn again at random)",
    )
    p.add_argument(
        "--ema",
        type=open_unit_interval,
        help="validate and keep a moving average of the weights, with this decay per step "
        "(e.g. 0.998), instead of the last step's weights",
    )
    p.add_argument(
        "--step-loss",
        type=non_negative_float,
        default=0.0,
        metavar="WEIGHT",
        help="also train a head on each plan action to say whether the plan refines up to "
        "it, from the labels' failing actions, with this weight (default 0: none)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--split-seed",
        type=int,
        help="the train/validation split's seed (default --seed): models for one ensemble "
        "share it (pigi ensemble)",
    )
    p.add_argument("--device", default="auto", help="auto (CUDA if available), cpu, cuda")
    p.add_argument("--threads", type=positive, help="torch CPU threads (default: torch's)")
    p.add_argument(
        "--max-minutes",
        type=non_negative_float,
        help="stop training where this has passed, mid-epoch; what was trained is validated",
    )
    p.add_argument("--no-images", action="store_true", help="ablation: no object images")
    p.add_argument("--no-init", action="store_true", help="ablation: no init literals")
    p.add_argument("--no-values", action="store_true", help="ablation: no continuous values")
    p.add_argument(
        "--part-parents",
        action="store_true",
        help="a door's or space's tokens carry its body too (docs/model.md: measured, not shipped)",
    )
    p.add_argument(
        "--object-ids",
        action="store_true",
        help="objects carry an identity tag besides their images (docs/model.md)",
    )
    p.add_argument(
        "--door-poses",
        action="store_true",
        help="init literals place each door's panel (docs/model.md)",
    )
    p.add_argument(
        "--shuts",
        action="store_true",
        help="init literals name the doors that, shut, close the goal item's way "
        "(Shuts(door, space); docs/model.md)",
    )
    p.add_argument(
        "--sizes",
        action="store_true",
        help="init literals give every body, door and region its size, which its image "
        "(a crop scaled to fit) does not (Extent(obj, s); docs/model.md)",
    )
    p.add_argument(
        "--clearances",
        action="store_true",
        help="a pull's token carries how near its handle's path comes to the open doors "
        "beside it, given the plan's earlier pulls (docs/model.md)",
    )
    p.add_argument(
        "--plan-values",
        action="store_true",
        help="plan tokens carry their objects' poses and angles (docs/model.md)",
    )
    p.add_argument(
        "--context-once",
        action="store_true",
        help="encode each problem's goal and init once and let its plans read them "
        "(a plan costs its own tokens only: faster scoring and training; docs/model.md)",
    )
    p.add_argument(
        "--plan-causal",
        action="store_true",
        help="with --context-once: each action attends to the actions before it alone, and "
        "the score is read at the last one (docs/model.md)",
    )
    p.add_argument(
        "--plan-slots",
        action="store_true",
        help="a plan action's token also projects its elements side by side, each place "
        "with its own weights, beside their mean (docs/model.md)",
    )
    p.add_argument(
        "--context-slots",
        action="store_true",
        help="the same as --plan-slots for the goal and init literals' tokens",
    )
    p.add_argument("--no-augment", action="store_true", help="no image augmentation")
    p.add_argument(
        "--no-calibrate",
        action="store_true",
        help="leave the scores as the network's sigmoid (by default the kept model's "
        "calibration is fitted on its training problems: docs/model.md)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_train)
    return p


def _ensemble(args: argparse.Namespace) -> None:
    from pathlib import Path

    from services.scorer.checkpoint import save_ensemble
    from services.scorer.train import calibrate_saved

    for member in args.member:
        if not Path(member).is_file():
            raise ValueError(f"--member {member}: no such checkpoint file")
    save_ensemble(args.out, args.member)
    out = {"out": args.out, "members": len(args.member)}
    if not args.no_validate:
        try:
            progress = calibrate_saved(args.out, args.out, "--member")["progress"]
        except ValueError as err:
            raise ValueError(f"{err}; or pass --no-validate") from None
        out.update(
            val=progress["metrics"],
            val_by_dataset=progress.get("metrics_by_dataset"),
            calibration=progress["calibration"],
        )
    print(json.dumps(out, indent=1))


def _calibrate(args: argparse.Namespace) -> None:
    from pathlib import Path

    from services.scorer.train import calibrate_saved

    if not Path(args.model).is_file():
        raise ValueError(f"--model {args.model}: no such checkpoint file")
    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    out = args.out or args.model
    record = calibrate_saved(args.model, out)["progress"]["calibration"]
    print(json.dumps({"out": out, "calibration": record}, indent=1))


def add_calibrate_parser(subparsers) -> argparse.ArgumentParser:
    """Add `calibrate` to `pigi`'s subparsers; sets `run=` to the handler."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit a trained checkpoint's calibration (its scores made odds) on its own "
        "training problems",
    )
    p.add_argument("--model", required=True, help="a trained checkpoint")
    p.add_argument("--out", help="checkpoint to write (default: --model, in place)")
    p.add_argument("--threads", type=positive, help="torch CPU threads")
    p.set_defaults(run=_calibrate)
    return p


def add_ensemble_parser(subparsers) -> argparse.ArgumentParser:
    """Add `ensemble` to `pigi`'s subparsers; sets `run=` to the handler."""
    p = subparsers.add_parser(
        "ensemble",
        help="one checkpoint of several trained models (same config): scores are the mean "
        "of their logits",
    )
    p.add_argument("--member", action="append", required=True, help="a trained checkpoint (repeat)")
    p.add_argument("--out", required=True, help="checkpoint to write, e.g. models/x.pt")
    p.add_argument(
        "--no-validate",
        action="store_true",
        help="do not fit the ensemble's calibration on the members' shared training "
        "problems, nor measure it on their validation problems (its scores are then the "
        "sigmoid of the mean logit)",
    )
    p.set_defaults(run=_ensemble)
    return p
