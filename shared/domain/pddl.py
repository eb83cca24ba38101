"""Writing a Problem as a PDDL problem for `fridges.pddl`."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from shared.domain.symbolic import Fact, init_facts
from shared.domain.symbols import to_pddl
from shared.schemas import Problem, RegionKind

DOMAIN_NAME = "fridges"


def domain_path() -> Path:
    return Path(str(files("shared.domain") / "fridges.pddl"))


def domain_text() -> str:
    return domain_path().read_text()


def _fact(fact: Fact) -> str:
    return "(" + " ".join([fact[0], *(to_pddl(a) for a in fact[1:])]) + ")"


def problem_to_pddl(problem: Problem) -> str:
    scene = problem.scene
    typed = [(to_pddl(name), "movable") for name in scene.movable_names()]
    typed += [
        (to_pddl(r.name), "surface" if r.kind == RegionKind.SURFACE else "space")
        for r in scene.regions
    ]
    typed += [(to_pddl(d), "door") for d in scene.door_names()]
    objects = "\n    ".join(f"{name} - {kind}" for name, kind in typed)
    init = "\n    ".join(_fact(f) for f in sorted(init_facts(problem)))
    goal = " ".join(_fact(("at", *lit.args)) for lit in problem.goal)
    return (
        f"(define (problem {problem.problem_set}-{problem.seed})\n"
        f"  (:domain {DOMAIN_NAME})\n"
        f"  (:objects\n    {objects})\n"
        f"  (:init\n    {init})\n"
        f"  (:goal (and {goal})))\n"
    )
