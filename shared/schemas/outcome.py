"""Typed outcomes of refining one task plan, and the planners that produce them.

A result that crosses a boundary is a value: a status, the failed action's index, the
sampler that ran out there and the parts it kept hitting. The one sentence a person
reads is rendered from these, once, by `describe`.
"""

from __future__ import annotations

from enum import StrEnum


class AttemptStatus(StrEnum):
    SUCCESS = "success"
    FAILURE = "failure"  # a sampler ran out of candidates at `failed_action`
    TIMEOUT = "timeout"  # the plan's budget (draws or seconds) ran out first
    PRECHECK = "precheck"  # stopped before any sampling: doors, a lid, no grasp that fits
    INVALID = "invalid"  # refined, but the validator refused the trajectory
    # its search ran in turns (`first_draws`) and was still stopped, draws unspent, when the
    # planner ended (a solution found first): no failure, and no refinement either
    STOPPED = "stopped"


class AttemptPass(StrEnum):
    """The pass of the batch-sorted planner that tried a plan (`batch_sorted.py`)."""

    FIRST = "first"  # its batch's plans over the batch's floor, in descending score
    SECOND_TRY = "second try"  # a search stopped after its first turn, gone on (`first_draws`)
    EARLY_RETRY = "early retry"  # failed once, tried again before set-aside plans it beats
    SET_ASIDE = "set aside"  # under its batch's floor, demoted, or pulling a door no goal involves
    RETRY = "retry"  # every plan again with fresh draws, once all have failed


class Sampler(StrEnum):
    """The step of an action's refinement that ran out of candidates."""

    BASE_POSE = "base pose"
    BASE_MOTION = "base motion"
    GRASP = "grasp"
    GRASP_WIDTH = "grasp width"
    INVERSE_KINEMATICS = "inverse kinematics"
    APPROACH = "approach"
    ARM_MOTION = "arm motion"
    RETREAT = "retreat"
    PLACEMENT = "placement"
    HOLDING = "holding"
    DOOR_ANGLE = "door angle"
    PULL_ARC = "pull arc"
    PULL_RETREAT = "pull retreat"
    OPENING = "opening"  # the precheck: the front of a space is shut by its doors
    COVER = "cover"  # the precheck: an open-top space (a basin, a pot) is covered over
    HAND = "hand"  # the precheck: no drawn grasp's hand fits at a pick from a space
    VALIDATION = "validation"  # the validator's replay of a refined plan


class PlannerName(StrEnum):
    """The planners a user can ask for: an order over task plans, with or without the
    prechecks (and K* told which items no side grasp carries through a front)."""

    BASELINE = "baseline"  # length order, prechecks on
    BASELINE_PAPER = "baseline-paper"  # the paper's baseline: length order, sampling only
    PIGI = "pigi"  # PIGINet's feasibility order
    ORACLE = "oracle"  # known labels first

    @property
    def precheck(self) -> bool:
        """Whether this planner's default is to run the prechecks (and tell K* of the
        items no side grasp carries through a front)."""
        return self != PlannerName.BASELINE_PAPER

    @property
    def demotes(self) -> bool:
        """Whether this planner's default is to refine plans that would meet a failure
        again after the others (the paper's baseline keeps plain length order)."""
        return self != PlannerName.BASELINE_PAPER


def describe(
    status: AttemptStatus,
    action: str | None = None,
    failed_action: int | None = None,
    sampler: Sampler | None = None,
    colliding: list[str] | tuple[str, ...] = (),
    violation: str | None = None,
) -> str:
    """The one line a person reads for an attempt; `action` is the failed action's text."""
    if status == AttemptStatus.SUCCESS:
        return "refined"
    where = f"action {failed_action} ({action})" if failed_action is not None else "plan"
    if status == AttemptStatus.INVALID:
        return f"{status}: the validator refused the refined plan: {violation}"
    hits = f"; collisions with {', '.join(colliding)}" if colliding else ""
    if status == AttemptStatus.STOPPED:
        if failed_action is None:
            return f"{status}: its draws so far met no failure"
        most = f" ({sampler}, most)" if sampler is not None else ""
        return f"{status}: {where} failed its draws so far{most}{hits}"
    if status == AttemptStatus.PRECHECK and sampler == Sampler.COVER:
        return f"{status}: {where}: the way in from above is covered by " + ", ".join(colliding)
    if status == AttemptStatus.PRECHECK and sampler == Sampler.HAND:
        return f"{status}: {where}: no grasp's hand fits past " + ", ".join(colliding)
    if status == AttemptStatus.PRECHECK and sampler == Sampler.GRASP_WIDTH:
        return f"{status}: {where}: no grasp fits " + ", ".join(colliding) + " for its next place"
    if status == AttemptStatus.PRECHECK:
        return f"{status}: {where}: the way through the front is shut by " + ", ".join(colliding)
    ran_out = f"{sampler} ran out" if sampler is not None else "nothing to sample"
    return f"{status}: {where}: {ran_out}{hits}"
