import json

import pytest
from pydantic import ValidationError

from shared.schemas import SCHEMA_VERSION, Action, Joint, Literal, Problem, TaskPlan, Value
from shared.schemas.io import SchemaError, parse
from tests.builders import one_fridge_problem


def test_problem_round_trips_through_json():
    problem = one_fridge_problem(door_angle=0.7)
    text = problem.model_dump_json()
    again = Problem.model_validate_json(text)
    assert again == problem
    assert again.model_dump_json() == text
    assert json.loads(text)["schema_version"] == SCHEMA_VERSION


def test_task_plan_text_round_trip():
    text = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
    plan = TaskPlan.parse(text)
    assert [a.name for a in plan.actions] == ["pull", "pick", "place"]
    assert str(plan) == text
    assert TaskPlan.model_validate_json(plan.model_dump_json()) == plan


def test_action_arity_is_checked():
    with pytest.raises(ValueError, match="place takes 2"):
        Action.parse("place(tomato1)")


def test_literal_with_values_prints_like_the_paper():
    pose = Value(id="p0", kind="pose", values=(0.1, 0.2, 0.7, 0.0))
    literal = Literal(predicate="Supported", args=("tomato1", "table2", pose))
    assert str(literal) == "Supported(tomato1, table2, p0)"
    assert literal.objects == ("tomato1", "table2")
    assert Literal.model_validate_json(literal.model_dump_json()) == literal


def test_value_length_depends_on_kind():
    with pytest.raises(ValidationError, match="pose value has 4 numbers"):
        Value(id="p0", kind="pose", values=(0.1,))


def test_joint_position_outside_limits_is_rejected():
    with pytest.raises(ValidationError, match="outside limits"):
        Joint(type="revolute", lower=0.0, upper=1.5, position=2.0)


def test_goal_with_unknown_object_names_it():
    data = one_fridge_problem().model_dump()
    data["goal"] = [{"predicate": "In", "args": ["banana9", "fridge1::space1"]}]
    with pytest.raises(SchemaError, match=r"goal.*unknown movable object 'banana9'"):
        parse(Problem, json.dumps(data), "p.json")


def test_goal_in_a_surface_is_rejected():
    data = one_fridge_problem().model_dump()
    data["goal"] = [{"predicate": "In", "args": ["tomato1", "table1"]}]
    with pytest.raises(SchemaError, match="'table1' is a surface"):
        parse(Problem, json.dumps(data))


def test_schema_error_names_the_field():
    data = one_fridge_problem().model_dump()
    data["scene"]["bodies"][0]["pose"]["x"] = "left"
    with pytest.raises(SchemaError, match=r"scene\.bodies\.0\.pose\.x"):
        parse(Problem, json.dumps(data), "p.json")


@pytest.mark.parametrize("old", ["success", "failure", "timeout"])
def test_dataset_labels_written_before_typed_outcomes_still_read(old):
    from shared.schemas.dataset import LabelledPlan
    from shared.schemas.outcome import AttemptStatus

    line = json.dumps(
        {"plan": "pick(tomato1)", "label": 0, "source": "refinement-failed", "outcome": old}
    )
    entry = LabelledPlan.model_validate_json(line)
    assert entry.outcome == AttemptStatus(old) and isinstance(entry.outcome, AttemptStatus)
    with pytest.raises(ValidationError):
        LabelledPlan.model_validate({**json.loads(line), "outcome": "maybe"})
