"""The `pigi` CLI as a user runs it: a real subprocess, exit codes and one-line errors."""

import json
import subprocess
import sys

import pytest

from tests.builders import one_fridge_problem


def pigi(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "services.cli.main", *args], capture_output=True, text=True
    )


def test_generate_then_list_task_plans(tmp_path):
    out = tmp_path / "p.json"
    done = pigi(
        "generate-problem", "--problem-set", "table-to-fridge", "--seed", "7", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["seed"] == 7
    listed = pigi("task-plans", str(out), "--k", "5", "--json")
    assert listed.returncode == 0, listed.stderr
    plans = json.loads(listed.stdout)["plans"]
    assert plans[0].startswith("pick(")


def _error_line(done: subprocess.CompletedProcess) -> str:
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


def test_unknown_problem_set(tmp_path):
    line = _error_line(
        pigi(
            "generate-problem",
            "--problem-set",
            "nope",
            "--seed",
            "1",
            "--out",
            str(tmp_path / "x.json"),
        )
    )
    assert "unknown problem set 'nope'" in line


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("{not json", "not valid JSON"),
        ('{"problem_set": "table-to-fridge"}', "seed: Field required"),
    ],
)
def test_bad_problem_files(tmp_path, content, expected):
    path = tmp_path / "p.json"
    path.write_text(content)
    assert expected in _error_line(pigi("task-plans", str(path)))


def test_unknown_object_in_goal(tmp_path):
    data = one_fridge_problem().model_dump(mode="json")
    data["goal"][0]["args"] = ["ghost1", "fridge1::space1"]
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    assert "unknown movable object 'ghost1'" in _error_line(pigi("task-plans", str(path)))


def test_missing_file(tmp_path):
    assert "cannot read" in _error_line(pigi("task-plans", str(tmp_path / "none.json")))


@pytest.mark.slow
def test_plan_then_validate(tmp_path):
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem(door_angle=2.0).model_dump_json())
    out = tmp_path / "s.json"
    done = pigi("plan", str(problem), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "refining pick(tomato1) place(tomato1, fridge1::space1)" in done.stdout
    assert "solved:" in done.stdout
    checked = pigi("validate", str(out))
    assert checked.returncode == 0 and checked.stdout.startswith("valid:")


def test_plan_takes_the_papers_baseline_and_the_precheck_flags():
    """In-process: the parsed flags give the scorer and the config `pigi plan` runs with."""
    from services.cli.main import _plan_config, _scorer, build_parser

    def parsed(*flags: str):
        return build_parser().parse_args(["plan", "p.json", *flags])

    paper = parsed("--planner", "baseline-paper")
    assert _scorer(paper).name == "baseline-paper"
    assert _plan_config(paper).precheck is False
    assert _plan_config(parsed("--planner", "baseline-paper", "--precheck")).precheck is True
    assert _plan_config(parsed("--no-precheck")).precheck is False
    assert _plan_config(parsed()).precheck is True
    assert _plan_config(parsed("--plan-attempts", "7")).budget.attempts == 7


def test_up_takes_every_services_port():
    """Two stacks on one machine: each service's port can be chosen (0: any free one)."""
    from services.cli.main import build_parser
    from services.stack.cli import _config

    args = build_parser().parse_args(
        ["up", "--port", "0", "--renderer-port", "9103", "--scorer-port", "0", "--redis-port", "0"]
    )
    assert _config(args).ports == {"planner": 0, "renderer": 9103, "scorer": 0, "redis": 0}
    assert _config(build_parser().parse_args(["up"])).ports == {}  # the defaults
    refused = pigi("up", "--scorer-port", "70000")
    assert refused.returncode == 2 and "--scorer-port" in refused.stderr


def test_plan_refuses_an_unknown_planner(tmp_path):
    done = pigi("plan", str(tmp_path / "p.json"), "--planner", "nope")
    assert done.returncode == 2 and "baseline-paper" in done.stderr


@pytest.mark.slow
def test_plan_with_the_papers_baseline(tmp_path):
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem(door_angle=2.0).model_dump_json())
    done = pigi("plan", str(problem), "--planner", "baseline-paper", "--out", str(tmp_path / "s"))
    assert done.returncode == 0, done.stderr
    assert "planner baseline-paper" in done.stdout and "solved:" in done.stdout
    assert json.loads((tmp_path / "s").read_text())["planner"] == "baseline-paper"


def test_plan_input_errors(tmp_path):
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem().model_dump_json())
    assert "needs --labels" in _error_line(pigi("plan", str(problem), "--planner", "oracle"))
    assert "not both" in _error_line(
        pigi("plan", str(problem), "--problem-set", "table-to-fridge", "--seed", "1")
    )
    assert "unknown problem set" in _error_line(pigi("plan", "--problem-set", "x", "--seed", "1"))
    labels = tmp_path / "labels.json"
    labels.write_text("[]")
    assert "labels: expected" in _error_line(
        pigi("plan", str(problem), "--planner", "oracle", "--labels", str(labels))
    )


def test_validate_rejects_a_failed_solution(tmp_path):
    from shared.schemas.solution import Solution

    path = tmp_path / "s.json"
    path.write_text(Solution(problem=one_fridge_problem(), planner="baseline").model_dump_json())
    done = pigi("validate", str(path))
    assert done.returncode == 1
    assert "no plan" in done.stdout


@pytest.mark.slow
def test_plan_with_an_unreachable_scorer_falls_back_to_baseline(tmp_path):
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem(door_angle=2.0).model_dump_json())
    out = tmp_path / "s.json"
    done = pigi(
        "plan",
        str(problem),
        "--planner",
        "pigi",
        "--scorer-url",
        "http://127.0.0.1:9",
        "--out",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    assert "could not be reached" in done.stdout
    stats = json.loads(out.read_text())["statistics"]
    assert stats["scorer_unavailable"] is True and stats["success"] is True


def test_plan_pigi_needs_a_scorer(tmp_path):
    problem = tmp_path / "p.json"
    problem.write_text(one_fridge_problem().model_dump_json())
    assert "exactly one of" in _error_line(pigi("plan", str(problem), "--planner", "pigi"))


@pytest.mark.slow  # plans and renders a GIF in subprocesses
def test_replay_writes_a_gif_and_refuses_what_it_cannot_write(tmp_path):
    from PIL import Image

    from tests.builders import one_fridge_solution

    solution = tmp_path / "s.json"
    solution.write_text(one_fridge_solution().model_dump_json())
    out = tmp_path / "replay.gif"
    small = ["--fps", "2", "--seconds", "1.5", "--width", "48", "--height", "36"]
    done = pigi("replay", str(solution), "--out", str(out), *small)
    assert done.returncode == 0, done.stderr
    assert "3 frames (1.5 s at 2 fps)" in done.stdout and "camera 'front' (48x36)" in done.stdout
    assert Image.open(out).size == (48, 36)
    line = _error_line(pigi("replay", str(solution), "--out", str(tmp_path / "r.png")))
    assert "write a .gif or an .mp4" in line
    line = _error_line(pigi("replay", str(solution), "--out", str(out), "--camera", "side"))
    assert "no camera 'side'" in line and "front" in line


def test_commands_without_a_model_do_not_import_torch():
    """The parser and the planning commands leave torch for the commands that load or
    train a model, so that `pigi` answers a usage error or a task-plan list quickly."""
    probe = (
        "import sys; from services.cli.main import build_parser; build_parser(); "
        "import services.planner.batch_sorted, services.planner.problems; "
        "print('torch' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"
