"""Hand-built golden problems for tests: small, readable, with known answers."""

from __future__ import annotations

import functools
import math

import numpy as np

from shared.assets import FOODS, FRIDGES, TABLES
from shared.domain.relations import region_frame
from shared.schemas import AABB, Literal, Pose, Problem, RobotConfig, Scene
from shared.world.robot import TUCKED_ARM


def one_fridge_problem(door_angle: float = 0.0, seed: int = 0) -> Problem:
    """A table with a one-door fridge on it and a tomato beside it; goal: tomato in fridge."""
    rng = np.random.default_rng(seed)
    table_params = {"height": 0.7, "width": 1.2, "depth": 0.7}
    table, top = TABLES["table-01"].build("table1", table_params, Pose(x=0.35), rng)
    fridge_asset = FRIDGES["fridge-01"]
    fridge_params = {
        "width": 0.42,
        "depth": 0.4,
        "height": 0.42,
        "layout": "single",
        "shelves": 0,
        "door1_hinge": "right",
        "door1_upper": 2.0,
    }
    fridge, space = fridge_asset.build(
        "fridge1", fridge_params, Pose(x=0.3, y=-0.25, z=0.701, yaw=math.pi), rng
    )
    door = fridge.links[0]
    door = door.model_copy(update={"joint": door.joint.model_copy(update={"position": door_angle})})
    fridge = fridge.model_copy(update={"links": [door]})
    tomato = FOODS["food-01"].build("tomato1", {"r": 0.032}, Pose(x=0.25, y=0.3, z=0.701), rng)
    scene = Scene(
        bounds=AABB(lower=(-2.0, -2.0, 0.0), upper=(2.0, 2.0, 2.0)),
        bodies=[table, fridge, tomato],
        regions=[top, space],
        robot=RobotConfig(base=(-0.8, 0.0, 0.0), arm=list(TUCKED_ARM)),
    )
    return Problem(
        problem_set="table-to-fridge",
        seed=seed,
        scene=scene,
        goal=[Literal(predicate="In", args=("tomato1", "fridge1::space1"))],
    )


def tomato_in_the_fridge(door_angle: float = 0.0) -> Problem:
    """`one_fridge_problem` with the tomato inside the fridge, 10 cm behind its front, and
    the goal to put it on the table: a pick from a space."""
    problem = one_fridge_problem(door_angle=door_angle)
    scene = problem.scene
    space = scene.region("fridge1::space1")
    hx, _, hz = space.half_extents
    at = region_frame(scene, space).compose(Pose(x=hx - 0.1, z=-hz + 0.001))
    bodies = [
        b.model_copy(update={"pose": Pose(x=at.x, y=at.y, z=at.z)}) if b.name == "tomato1" else b
        for b in scene.bodies
    ]
    return problem.model_copy(
        update={
            "scene": scene.model_copy(update={"bodies": bodies}),
            "goal": [Literal(predicate="On", args=("tomato1", "table1"))],
        }
    )


@functools.cache
def _one_fridge_solution(door_angle: float):
    from services.planner.batch_sorted import PlannerConfig, plan
    from services.planner.scoring import BaselineScorer

    solution = plan(one_fridge_problem(door_angle), BaselineScorer(), PlannerConfig(seed=0))
    assert solution.statistics.success
    return solution


def one_fridge_solution(door_angle: float = 0.0):
    """The baseline planner's Solution of `one_fridge_problem(door_angle)` (refine seed 0;
    shut: pull, pick, place), planned once per process; a copy, free to tamper with."""
    return _one_fridge_solution(door_angle).model_copy(deep=True)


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


def stand_in_failure(plan) -> int:
    """Where a stand-in negative fails: its first action that is not a pull."""
    from shared.schemas.plan import ActionName

    kinds = [a.name for a in plan.actions]
    return next((i for i, kind in enumerate(kinds) if kind != ActionName.PULL), len(kinds) - 1)


def tiny_dataset(directory, n_problems: int, k: int):
    """A labelled table-to-fridge dataset of `n_problems` with stand-in labels (tests only:
    fast to make, and enough for the trainer and the scorer to run on)."""
    from services.planner.problems import generate_problem
    from services.planner.task_planning import plan_topk
    from services.scorer.data import dump_records
    from shared.schemas.dataset import LabelledPlan, LabelSource

    records = []
    for seed in range(n_problems):
        problem = generate_problem("table-to-fridge", seed)
        labelled = []
        for p in plan_topk(problem, k=k).plans:
            label = stand_in_label(problem, p)
            labelled.append(
                LabelledPlan(
                    plan=p.skeleton,
                    label=label,
                    source=LabelSource.REFINED,
                    failed_action=None if label else stand_in_failure(p),
                )
            )
        records.append(solved_record("table-to-fridge", seed, labelled, problem=problem))
    dump_records(directory, records)
    return directory


def train_tiny(dataset, out, epochs: int, **options) -> dict:
    """A tiny model trained on `dataset` (`tiny_dataset`) into `out`; `options` are further
    `TrainConfig` fields (seed, split_seed, ema, ...). Returns the progress record."""
    from services.scorer.train import TrainConfig, train

    cfg = TrainConfig(
        datasets=[str(dataset)],
        out=str(out),
        epochs=epochs,
        batch_problems=3,
        lr=2e-3,
        progress=False,
        device="cpu",
        model={"d_model": 32, "d_ff": 64, "cnn_channels": (8, 16, 16, 16), "dropout": 0.0},
        **options,
    )
    return train(cfg)


def solved_record(problem_set: str, seed: int, plans, problem=None, solution=None):
    """A solved clean-label dataset record holding `plans` (LabelledPlan)."""
    from shared.schemas.dataset import ProblemRecord, RecordStatus

    return ProblemRecord(
        problem_set=problem_set,
        seed=seed,
        labels="refined",
        status=RecordStatus.SOLVED,
        problem=problem,
        plans=plans,
        solution=solution,
    )
