"""What a failed refinement says about the plans not yet tried.

A refinement that fails at action i failed to take that action from the symbolic state the
actions before it reach. Every other candidate that takes the same action from the same
symbolic state meets the same geometry there (the same door that will not swing, the same
item out of reach), however it got there: the same actions, or the same pulls in another
order.

A failure also names what its samplers kept hitting (`PlanAttempt.colliding`: the doors
in the way, an item on the path). When some of those are things a plan can change (a door
it can pull, an item it can move), the step that failed is the action with *those* parts as
they were: a plan that takes the same action with the blamed doors and items as they were
meets the same obstacle, whatever else it pulled first; one that pulled a blamed door is a
new try. Without such parts, the whole symbolic state counts. A pick from a space or a
place into one counts its space's own doors too, blamed or not (`frame`): they frame the
opening the hand goes through, so a plan that pulled another of them reaches in another
way (the failure names the three parts hit most, and the neighbour's doors, hit often,
can crowd out the one that decided it).

One failure says more than its state (`grasp=True`): a pick the precheck refused because
no grasp could hold the item for its next place (`Sampler.GRASP_WIDTH`, `fitting.py`)
failed for the item as the scene put it and that next place, whatever the doors. Every
plan that picks the item where it stands for the same next place, whatever it pulled or
moved first, is refused the same way; one that set the item down somewhere first (a
regrasp) or takes it elsewhere next is a new try. (A sampled failure that ran out for
width mostly is not the same: some draws fit and failed on something else.)

The planner refines plans that meet a failure later, after the plans that meet none, and
among them the ones that meet fewer first. Demoted, never dropped: the planner stays
complete. Measured on the clean Fridges datasets (`bench/failed_steps.py`,
docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Collection
from contextlib import suppress
from dataclasses import dataclass, field
from functools import cached_property

from shared.domain.symbolic import Fact, State, Task
from shared.domain.symbols import SEPARATOR
from shared.schemas import TaskPlan
from shared.schemas.outcome import AttemptStatus, Sampler
from shared.schemas.plan import Action, ActionName, next_place

# Outcomes that name the action the samplers gave up on (a search stopped after a turn,
# `first_draws`: where its draws failed so far). An `invalid` refinement reached the end,
# so it says nothing about a step.
_EVIDENCE = frozenset(
    {AttemptStatus.FAILURE, AttemptStatus.TIMEOUT, AttemptStatus.PRECHECK, AttemptStatus.STOPPED}
)
_ACTING = (ActionName.PICK, ActionName.PULL)  # what makes a part one a plan can change

Parts = frozenset[str]


@dataclass(frozen=True)
class _Step:
    """One action of a plan, with the symbolic state it is taken from (None when there is
    no task, or the task cannot run the plan: then the actions before it stand for it)."""

    action: Action
    prefix: tuple[Action, ...]  # the actions up to and including this one
    state: State | None
    rest: tuple[Action, ...] = ()  # the actions after this one

    @cached_property
    def first_hold(self) -> tuple[str, str | None] | None:
        """For a pick of an item no earlier action placed: the item, and the region the
        plan places it in next (None if none); else None."""
        if self.action.name != ActionName.PICK:
            return None
        item = self.action.args[0]
        if any(a.name == ActionName.PLACE and a.args[0] == item for a in self.prefix):
            return None
        return item, next_place(self.prefix + self.rest, item, len(self.prefix) - 1)

    @cached_property
    def _facts_of(self) -> dict[str, frozenset[Fact]]:
        facts: dict[str, set[Fact]] = {}
        for fact in self.state or ():
            if len(fact) > 1:
                facts.setdefault(fact[1], set()).add(fact)
        return {name: frozenset(f) for name, f in facts.items()}

    def about(self, parts: Parts) -> tuple[frozenset[Fact], ...]:
        """The state's facts about each of `parts` (a door pulled, where an item is)."""
        return tuple(self._facts_of.get(name, frozenset()) for name in sorted(parts))


@dataclass(frozen=True)
class _Failure:
    step: _Step
    # the blamed parts a plan can change (and, with `frame`, its space's doors); empty: the
    # whole state counts
    parts: Parts
    grasp: bool = False  # a first pick no grasp fits: its item and next place count

    @cached_property
    def _facts(self) -> tuple[frozenset[Fact], ...]:
        return self.step.about(self.parts)

    def met_by(self, step: _Step) -> bool:
        if self.grasp:
            return step.first_hold == self.step.first_hold
        if self.step.state is None or step.state is None:
            return (
                self.step.state is None and step.state is None and step.prefix == self.step.prefix
            )
        if step.action != self.step.action:
            return False
        if not self.parts:
            return step.state == self.step.state
        return step.about(self.parts) == self._facts


@dataclass
class _Plan:
    steps: list[_Step]
    checked: int = 0  # failures looked at so far
    met: int = 0  # of them, the ones this plan meets


@dataclass
class FailedSteps:
    """The failures refinement has met in one problem, and which plans would meet them
    again. `blame=False` keys every failure on the whole state (the rule before blame);
    `grasp=False` keys a pick no grasp fits as any other failure; `frame=False` keys a
    blamed pick or place on the blamed parts alone, not on its space's doors too."""

    task: Task | None = None
    blame: bool = True
    grasp: bool = True
    frame: bool = True
    _failures: list[_Failure] = field(default_factory=list)
    _plans: dict[str, _Plan] = field(default_factory=dict)  # by skeleton: asked about often

    def __post_init__(self) -> None:
        operators = self.task.operators if self.task is not None else ()
        self._changeable = frozenset(
            op.action.args[0] for op in operators if op.action.name in _ACTING
        )

    def __len__(self) -> int:
        return len(self._failures)

    def record(
        self,
        task_plan: TaskPlan,
        status: AttemptStatus,
        failed_action: int | None,
        colliding: Collection[str] = (),
        sampler: Sampler | None = None,
    ) -> None:
        if status not in _EVIDENCE or failed_action is None:
            return
        step = self._plan(task_plan).steps[failed_action]
        unfitting = status == AttemptStatus.PRECHECK and sampler == Sampler.GRASP_WIDTH
        if self.grasp and unfitting and step.first_hold is not None:
            self._failures.append(_Failure(step, frozenset(), grasp=True))
            return
        # The parts the failure blames that a plan can change, the acted-on ones aside (an
        # item picked always meets itself).
        parts = frozenset(colliding) & self._changeable if self.blame else frozenset()
        parts -= set(step.action.args)
        if parts and self.frame:
            parts |= self._framing(step)
        self._failures.append(_Failure(step, parts))

    def _framing(self, step: _Step) -> Parts:
        """The doors of the body whose space a pick takes from or a place puts into: they
        frame the opening the hand goes through, whatever the failure blamed most."""
        action = step.action
        region = None
        if action.name == ActionName.PLACE:
            region = action.args[1]
        elif action.name == ActionName.PICK:
            facts = step.about(frozenset({action.args[0]}))[0]
            region = next((f[2] for f in facts if f[0] == "at"), None)
        body, separator, _ = (region or "").partition(SEPARATOR)
        if not separator:  # a table or a counter: no doors
            return frozenset()
        return frozenset(part for part in self._changeable if part.startswith(body + SEPARATOR))

    def covers(self, task_plan: TaskPlan) -> bool:
        """Whether the plan would meet a failure again (the failed plan itself included)."""
        return self.failures(task_plan) > 0

    def failures(self, task_plan: TaskPlan) -> int:
        """How many recorded failures the plan would meet again: among demoted plans, one
        that meets one failure goes before one that meets two (refinement samples, so a
        step can fail once and still be feasible)."""
        plan = self._plan(task_plan)
        for failure in self._failures[plan.checked :]:
            plan.met += any(failure.met_by(step) for step in plan.steps)
        plan.checked = len(self._failures)
        return plan.met

    def _plan(self, task_plan: TaskPlan) -> _Plan:
        key = task_plan.skeleton
        if key not in self._plans:
            self._plans[key] = _Plan(self._steps(task_plan))
        return self._plans[key]

    def _steps(self, task_plan: TaskPlan) -> list[_Step]:
        actions = tuple(task_plan.actions)
        states: list[State | None] = [None] * len(actions)
        if self.task is not None:
            with suppress(ValueError):  # a plan the task cannot run keeps its prefixes
                states = self.task.run(task_plan)[: len(actions)]
        return [
            _Step(a, actions[: i + 1], s, actions[i + 1 :])
            for i, (a, s) in enumerate(zip(actions, states, strict=True))
        ]
