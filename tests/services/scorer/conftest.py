"""Shared fixtures: a tiny labelled dataset (stand-in labels, tests only) and a model."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def stand_in_label(problem, plan) -> int:
    """Tests only: feasible iff every door of a goal fridge that is nearly closed is pulled."""
    pulled = {a.args[0] for a in plan.actions if a.name == "pull"}
    goal_bodies = {lit.args[1].split("::")[0] for lit in problem.goal}
    for body in problem.scene.bodies:
        if body.name not in goal_bodies:
            continue
        for door in body.doors:
            name = f"{body.name}::{door.name}"
            if door.joint.position < 0.5 * door.joint.upper and name not in pulled:
                return 0
    return int(len(plan.actions) <= 3 + len(pulled))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    from services.planner.problems import generate_problem
    from services.planner.task_planning import plan_topk
    from services.scorer.data import dump_records
    from shared.schemas.dataset import LabelledPlan, LabelSource, ProblemRecord, RecordStatus

    records = []
    for seed in range(10):
        problem = generate_problem("table-to-fridge", seed)
        plans = plan_topk(problem, k=12).plans
        labelled = [
            LabelledPlan(
                plan=p.skeleton, label=stand_in_label(problem, p), source=LabelSource.REFINED
            )
            for p in plans
        ]
        records.append(
            ProblemRecord(
                problem_set="table-to-fridge",
                seed=seed,
                labels="refined",
                status=RecordStatus.SOLVED,
                problem=problem,
                plans=labelled,
            )
        )
    path = tmp_path_factory.mktemp("data") / "table-to-fridge"
    dump_records(path, records)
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
