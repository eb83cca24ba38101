"""The grounded symbolic layer: facts, operators, and plan simulation.

Mirrors `fridges.pddl` (and, for a kitchen, `kitchens.pddl`) in plain Python, so task
plans can be checked without a planner: a grounded operator holds frozensets of
preconditions and effects; `applicable` is a subset test and `apply` is
`(state - delete) | add`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise, product

from shared.domain.grasp_fit import unfit_for_fronts
from shared.domain.relations import covered_space, locate
from shared.schemas import Action, ActionName, Category, Problem, RegionKind, TaskPlan

Fact = tuple[str, ...]
State = frozenset[Fact]
DOOR_FULLY_OPEN_MARGIN = 0.05  # a door this close to its upper limit cannot be pulled further
# A sink holding more objects than this is crowded: nothing more goes in; a pot holds one.
# (What goes into a covered pot is left to geometry: the refiner's cover check.)
CAPACITY = {Category.SINK: 2, Category.POT: 0}
KITCHEN_CATEGORIES = frozenset({Category.LID, Category.POT, Category.SINK})


@dataclass(frozen=True)
class Operator:
    action: Action
    pre: frozenset[Fact]
    neg: frozenset[Fact]
    add: frozenset[Fact]
    delete: frozenset[Fact]

    def applicable(self, state: State) -> bool:
        return self.pre <= state and not (self.neg & state)

    def apply(self, state: State) -> State:
        return (state - self.delete) | self.add


@dataclass(frozen=True)
class Task:
    init: State
    goal: frozenset[Fact]
    operators: tuple[Operator, ...]

    def goal_reached(self, state: State) -> bool:
        return self.goal <= state

    def successors(self, state: State) -> list[Operator]:
        """Applicable operators; none once the goal holds (the domain's goal guard)."""
        if self.goal_reached(state):
            return []
        return [op for op in self.operators if op.applicable(state)]

    def step(self, state: State, action: Action) -> State:
        """Apply a task-plan action (whose `pick` names no region) or raise ValueError."""
        for op in self.successors(state):
            if op.action.name == action.name and op.action.args[: len(action.args)] == action.args:
                return op.apply(state)
        raise ValueError(f"{action} is not applicable")

    def run(self, plan: TaskPlan) -> list[State]:
        """The states visited by `plan`, initial state first."""
        states = [self.init]
        for i, action in enumerate(plan.actions):
            try:
                states.append(self.step(states[-1], action))
            except ValueError as err:
                raise ValueError(f"step {i}: {err}") from None
        return states

    def solves(self, plan: TaskPlan) -> bool:
        try:
            return self.goal_reached(self.run(plan)[-1])
        except ValueError:
            return False


def is_kitchen(problem: Problem) -> bool:
    """Whether the problem needs the Kitchens domain (a lid, a pot or a sink in the scene)."""
    return any(b.category in KITCHEN_CATEGORIES for b in problem.scene.bodies)


def _open_top(problem: Problem) -> set[str]:
    """The spaces entered from above: a sink's basin, a pot's inside."""
    scene = problem.scene
    return {
        r.name
        for r in scene.regions
        if r.kind == RegionKind.SPACE
        and scene.body(r.body).category in (Category.SINK, Category.POT)
    }


def involved_bodies(problem: Problem) -> set[str]:
    """The bodies whose doors a kitchen's plan may pull: those holding a goal region or a
    goal item. A kitchen has up to 10 doors, and K* would otherwise spend its plans on
    every order of pulls of doors no goal goes through (opening one wider never clears
    the way into another)."""
    scene = problem.scene
    bodies: set[str] = set()
    for lit in problem.goal:
        item, target = lit.args
        bodies.add(scene.region(target).body)
        start = locate(scene, item)
        if start is not None:
            bodies.add(start.body)
    return bodies


def init_facts(problem: Problem, grasp_fit: bool = True) -> State:
    """The initial state; `grasp_fit` False leaves out what `grasp_fit.unfit_for_fronts`
    knows (the paper's planner, `baseline-paper`, does not know it)."""
    scene = problem.scene
    facts: set[Fact] = {("handempty",)}
    held: dict[str, int] = {}
    for name in scene.movable_names():
        region = locate(scene, name)
        if region is not None:
            facts.add(("at", name, region.name))
            held[region.name] = held.get(region.name, 0) + 1
        elif scene.body(name).category == Category.LID:
            pot = covered_space(scene, name)
            if pot is not None:
                facts |= {("covers", name, pot.name), ("covered", pot.name)}
    open_top = _open_top(problem)
    for region in scene.regions:
        if region.kind == RegionKind.SPACE and region.name not in open_top:
            facts.add(("fronted", region.name))
    # An item no side grasp carries through a front from where it stands goes into a space
    # only once set down elsewhere and taken again, as one taken out of a basin or a pot.
    if grasp_fit:
        facts |= {("in-open", name) for name in unfit_for_fronts(problem)}
    if is_kitchen(problem):
        for region in scene.regions:
            capacity = CAPACITY.get(scene.body(region.body).category)
            if capacity is not None and held.get(region.name, 0) > capacity:
                facts.add(("crowded", region.name))
            if region.name in open_top:
                facts.add(("open-top", region.name))
        for name in scene.movable_names():
            region = locate(scene, name)
            if scene.body(name).category == Category.LID:
                facts.add(("top-only", name))
            elif region is not None and region.name in open_top:
                facts.add(("in-open", name))
    involved = involved_bodies(problem) if is_kitchen(problem) else None
    for body in scene.bodies:
        if involved is not None and body.name not in involved:
            continue
        for door in body.doors:
            if door.joint.position < door.joint.upper - DOOR_FULLY_OPEN_MARGIN:
                facts.add(("pullable", f"{body.name}::{door.name}"))
    # The domains' goal guard: the goals, the first one and each later one with the one
    # before it, and those already achieved.
    goals = [lit.args for lit in problem.goal]
    facts |= {("goal-at", *goal) for goal in goals}
    facts |= {("achieved", *goal) for goal in goals if ("at", *goal) in facts}
    facts.add(("goal-first", *goals[0]))
    facts |= {("goal-after", *goal, *before) for before, goal in pairwise(goals)}
    return frozenset(facts)


def goal_facts(problem: Problem) -> frozenset[Fact]:
    return frozenset(("at", *lit.args) for lit in problem.goal)


def ground(problem: Problem, grasp_fit: bool = True) -> Task:
    scene = problem.scene
    movables = scene.movable_names()
    regions = [r.name for r in scene.regions]
    kitchen = is_kitchen(problem)
    init = init_facts(problem, grasp_fit)
    fronted = {f[1] for f in init if f[0] == "fronted"}
    open_top = {f[1] for f in init if f[0] == "open-top"}
    ops: list[Operator] = []
    for o, r in product(movables, regions):
        # A kitchen's region may be crowded (a full sink or pot) or covered (by a lid):
        # nothing comes out of a covered pot but the lid; what goes in is left to geometry
        # (optimistic, as doors are).
        blocked = {("crowded", r)} if kitchen else set()
        covered = {("covered", r)} if kitchen else set()
        cleared = {("covers", o, r), ("covered", r), ("crowded", r)} if kitchen else set()
        # Out of a basin or a pot the hand holds the item from above.
        from_above = {("in-open", o)} if r in open_top else set()
        ops.append(
            Operator(
                action=Action(name=ActionName.PICK, args=(o, r)),
                pre=frozenset({("handempty",), ("at", o, r)}),
                neg=frozenset(covered),
                add=frozenset({("holding", o), ("left", o, r), *from_above}),
                delete=frozenset({("handempty",), ("at", o, r), *cleared}),
            )
        )
        if kitchen and scene.body(o).category == Category.LID:
            # The lid comes off the pot it covers (the same pick, from the pot's inside).
            ops.append(
                Operator(
                    action=Action(name=ActionName.PICK, args=(o, r)),
                    pre=frozenset({("handempty",), ("covers", o, r)}),
                    neg=frozenset(),
                    add=frozenset({("holding", o), ("left", o, r)}),
                    # taking the lid off leaves what is inside the pot where it is
                    delete=frozenset({("handempty",), *cleared} - {("crowded", r)}),
                )
            )
        # Into a space through its front only what the hand holds from the side.
        from_side = {("top-only", o), ("in-open", o)} if r in fronted else set()
        put_down = {("in-open", o)}  # taken again, it is from the side
        ops.append(
            Operator(
                action=Action(name=ActionName.PLACE, args=(o, r)),
                pre=frozenset({("holding", o)}),
                neg=frozenset({("left", o, r), *blocked, *from_side}),
                add=frozenset({("at", o, r), ("handempty",)}),
                delete=frozenset({("holding", o), *put_down}),
            )
        )
    for d in scene.door_names():
        ops.append(
            Operator(
                action=Action(name=ActionName.PULL, args=(d,)),
                pre=frozenset({("handempty",), ("pullable", d)}),
                neg=frozenset({("pulled", d)}),
                add=frozenset({("pulled", d)}),
                delete=frozenset(),
            )
        )
    return Task(init=init, goal=goal_facts(problem), operators=tuple(ops))


def region_kinds(problem: Problem) -> dict[str, RegionKind]:
    return {r.name: r.kind for r in problem.scene.regions}
