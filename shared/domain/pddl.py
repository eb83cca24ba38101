"""Writing a Problem as a PDDL problem for `fridges.pddl`, or `kitchens.pddl` for a
kitchen (a lid, a pot or a sink in the scene: `symbolic.is_kitchen`)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from shared.domain.symbolic import Fact, init_facts, is_kitchen
from shared.domain.symbols import to_pddl
from shared.schemas import Problem, RegionKind

DOMAIN_NAME = "fridges"
KITCHENS_DOMAIN_NAME = "kitchens"


def domain_name(problem: Problem | None = None) -> str:
    return KITCHENS_DOMAIN_NAME if problem is not None and is_kitchen(problem) else DOMAIN_NAME


def domain_path(problem: Problem | None = None) -> Path:
    """The domain file for `problem` (the Fridges domain when none is given)."""
    return Path(str(files("shared.domain") / f"{domain_name(problem)}.pddl"))


def domain_text(problem: Problem | None = None) -> str:
    return domain_path(problem).read_text()


def _fact(fact: Fact) -> str:
    return "(" + " ".join([fact[0], *(to_pddl(a) for a in fact[1:])]) + ")"


def problem_to_pddl(problem: Problem, grasp_fit: bool = True) -> str:
    """The PDDL problem; `grasp_fit` as for `symbolic.init_facts`."""
    scene = problem.scene
    typed = [(to_pddl(name), "movable") for name in scene.movable_names()]
    typed += [
        (to_pddl(r.name), "surface" if r.kind == RegionKind.SURFACE else "space")
        for r in scene.regions
    ]
    typed += [(to_pddl(d), "door") for d in scene.door_names()]
    objects = "\n    ".join(f"{name} - {kind}" for name, kind in typed)
    init = "\n    ".join(_fact(f) for f in sorted(init_facts(problem, grasp_fit)))
    goal = " ".join(_fact(("at", *lit.args)) for lit in problem.goal)
    return (
        f"(define (problem {problem.problem_set}-{problem.seed})\n"
        f"  (:domain {domain_name(problem)})\n"
        f"  (:objects\n    {objects})\n"
        f"  (:init\n    {init})\n"
        f"  (:goal (and {goal})))\n"
    )
