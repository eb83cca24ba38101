"""Schema bounds (shared/schemas/limits.py): non-finite and absurd numbers, list caps and
out-of-bounds positions are refused naming the field; every generated problem passes."""

from __future__ import annotations

import json

import pytest

from services.cli.main import main as pigi
from services.planner.problems import PROBLEM_SETS
from shared.schemas import Problem, Scene
from shared.schemas.io import SchemaError, parse
from shared.schemas.jobs import JobRequest
from shared.schemas.limits import (
    MAX_BODIES,
    MAX_SEED,
    OverLimit,
    scene_over_limit,
)
from tests.builders import one_fridge_problem
from tests.generated import generated

NAN, INF = float("nan"), float("inf")


def _problem() -> dict:
    return one_fridge_problem().model_dump(mode="json")


def _set(data: dict, path: str, value) -> dict:
    """`data` with the value at a dotted path ("scene.bodies.0.pose.x") replaced."""
    *head, last = [int(p) if p.isdigit() else p for p in path.split(".")]
    node = data
    for part in head:
        node = node[part]
    node[last] = value
    return data


def _refusal(data: dict) -> str:
    with pytest.raises(SchemaError) as err:
        parse(Problem, json.dumps(data), "p.json")
    message = str(err.value)
    assert "\n" not in message
    return message


# (field, bad value, what the one-line error names)
BAD_NUMBERS = [
    ("scene.bodies.2.pose.x", NAN, "scene.bodies.2.pose.x: Input should be a finite number"),
    ("scene.bodies.2.pose.y", INF, "scene.bodies.2.pose.y: Input should be a finite number"),
    ("scene.bodies.2.pose.yaw", -INF, "scene.bodies.2.pose.yaw: Input should be a finite"),
    ("scene.bodies.2.pose.yaw", 1e308, "scene.bodies.2.pose.yaw: Input should be less than"),
    ("scene.bodies.0.shapes.0.half_extents.1", 1e308, "shapes.0.box.half_extents.1: Input"),
    ("scene.bodies.0.shapes.0.half_extents.1", NAN, "shapes.0.box.half_extents.1: Input"),
    ("scene.bodies.0.shapes.0.half_extents.1", 6.0, "half_extents.1: Input should be less"),
    ("scene.bodies.2.shapes.0.radius", INF, "scene.bodies.2.shapes.0.sphere.radius"),
    ("scene.bodies.0.shapes.0.pose.z", 50.0, "MAX_SIZE=5.0"),
    ("scene.bodies.1.links.0.joint.position", NAN, "links.0.joint.position: Input should be"),
    ("scene.bodies.1.links.0.joint.axis.2", NAN, "links.0.joint.axis.2"),
    ("scene.bodies.1.links.0.joint.origin.x", 1e308, "links.0.joint.origin.x"),
    ("scene.bodies.0.rgba.0", NAN, "scene.bodies.0.rgba.0"),
    ("scene.bodies.1.asset.params.width", NAN, "scene.bodies.1.asset.params.width"),
    ("scene.regions.0.half_extents.0", INF, "scene.regions.0.half_extents.0"),
    ("scene.regions.0.box_pose.x", NAN, "scene.regions.0.box_pose.x"),
    ("scene.bounds.upper.0", INF, "scene.bounds.upper.0"),
    ("scene.bounds.upper.0", 1e308, "scene.bounds.upper.0"),
    ("scene.robot.base.0", NAN, "scene.robot.base.0"),
    ("scene.robot.arm.3", INF, "scene.robot.arm.3"),
    ("seed", 2**64, "seed: Input should be less than or equal to 9223372036854775807"),
]


@pytest.mark.parametrize(("path", "value", "named"), BAD_NUMBERS)
def test_non_finite_and_absurd_numbers_are_refused_naming_the_field(path, value, named):
    assert named in _refusal(_set(_problem(), path, value))


def test_positions_lie_within_the_scenes_bounds():
    message = _refusal(_set(_problem(), "scene.bodies.2.pose.x", 7.0))
    assert "bodies.2.pose.x (tomato1): 7.0 is outside the scene's bounds" in message
    message = _refusal(_set(_problem(), "scene.robot.base.1", -2.5))
    assert "robot.base y: -2.5 is outside the scene's bounds" in message
    message = _refusal(_set(_problem(), "scene.bounds.lower", [3.0, -2.0, 0.0]))
    assert "scene.bounds: Value error, lower" in message


def test_list_lengths_are_capped():
    data = _problem()
    extra = data["scene"]["bodies"][0]
    data["scene"]["bodies"] += [{**extra, "name": f"extra{i}"} for i in range(3000)]
    message = _refusal(data)
    assert f"scene.bodies: List should have at most {MAX_BODIES} items" in message
    data = _problem()
    data["goal"] = data["goal"] * 17
    assert "goal: List should have at most 16 items" in _refusal(data)
    data = _set(_problem(), "scene.bodies.0.name", "a" * 65)
    assert "scene.bodies.0.name: String should have at most 64 characters" in _refusal(data)


def test_job_options_are_bounded():
    base = {"problem_set": "table-to-fridge", "seed": 1}
    for options, field in [
        ({"k": 2**70}, "options.k"),
        ({"plan_attempts": 2**64}, "options.plan_attempts"),
        ({"plan_attempts": 0}, "options.plan_attempts"),
        ({"refine_seed": -1}, "options.refine_seed"),
        ({"refine_seed": MAX_SEED + 1}, "options.refine_seed"),
        ({"plan_seconds": INF}, "options.plan_seconds"),
        ({"plan_seconds": 1e12}, "options.plan_seconds"),
        ({"max_seconds": NAN}, "options.max_seconds"),
        ({"threshold": NAN}, "options.threshold"),
    ]:
        with pytest.raises(SchemaError, match=rf"^job: {field}: "):
            parse(JobRequest, json.dumps({**base, "options": options}), "job")
    with pytest.raises(SchemaError, match=r"^job: seed: "):
        parse(JobRequest, json.dumps({**base, "seed": 2**64}), "job")
    oracle = {**base, "planner": "oracle", "labels": {"pick(tomato1)": NAN}}
    with pytest.raises(SchemaError, match=r"^job: labels\.pick\(tomato1\): "):
        parse(JobRequest, json.dumps(oracle), "job")
    # the largest values pass
    JobRequest.model_validate(
        {**base, "seed": MAX_SEED, "options": {"refine_seed": MAX_SEED, "plan_attempts": 10**6}}
    )


@pytest.mark.parametrize(
    "seeds",
    [
        pytest.param((0, 1, 100000, MAX_SEED), id="fast"),
        pytest.param((*range(2, 12), 100001, 100002), id="more", marks=pytest.mark.slow),
    ],
)
@pytest.mark.parametrize("problem_set", PROBLEM_SETS)
def test_generated_problems_validate(problem_set, seeds):
    """The generator builds through the validating schemas; the JSON reads back equal."""
    for seed in seeds:
        problem = generated(problem_set, seed)
        text = problem.model_dump_json()
        assert Problem.model_validate_json(text).model_dump_json() == text
        assert scene_over_limit(problem.scene, 128, 1024) is None


def test_scene_over_limit_names_the_setting():
    scene: Scene = one_fridge_problem().scene
    # bodies table1, fridge1, tomato1; regions table1 (its top), fridge1::space1; a door
    assert scene.object_names() == {"table1", "fridge1", "tomato1", "fridge1::space1"} | {
        "fridge1::door1"
    }
    over = scene_over_limit(scene, max_objects=4, max_shapes=1024)
    assert over == OverLimit("max_objects", "number of objects", 5, 4)
    assert str(over) == "number of objects 5 exceeds the limit max_objects=4"
    over = scene_over_limit(scene, max_objects=5, max_shapes=3)
    assert over is not None and over.setting == "max_shapes" and over.limit == 3


def test_cli_prints_one_line_and_exits_2_on_a_bad_problem(tmp_path, capsys):
    path = tmp_path / "p.json"
    data = _set(_problem(), "scene.bodies.0.shapes.0.half_extents.0", 1e308)
    path.write_text(json.dumps(data))
    assert pigi(["task-plans", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "scene.bodies.0.shapes.0.box.half_extents.0: Input should be less than" in err[0]
    path.write_text(json.dumps(_set(_problem(), "scene.bodies.2.pose.z", NAN)))
    assert pigi(["task-plans", str(path)]) == 2
    assert "scene.bodies.2.pose.z: Input should be a finite number" in capsys.readouterr().err
