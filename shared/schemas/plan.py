"""Task plans: ordered actions with discrete arguments only, e.g. `pull(fridge1::door1)`."""

from __future__ import annotations

import re
from collections.abc import Sequence
from enum import StrEnum
from typing import Annotated

from pydantic import Field

from shared.schemas.geometry import Frozen
from shared.schemas.limits import MAX_PLAN_ACTIONS, MAX_REF


class ActionName(StrEnum):
    PICK = "pick"
    PLACE = "place"
    PULL = "pull"


ARITY = {ActionName.PICK: 1, ActionName.PLACE: 2, ActionName.PULL: 1}
_ACTION_TEXT = re.compile(r"^\s*([a-z]+)\(([^()]*)\)\s*$")


class Action(Frozen):
    name: ActionName
    args: tuple[Annotated[str, Field(max_length=MAX_REF)], ...] = Field(
        max_length=max(ARITY.values())
    )

    def __str__(self) -> str:
        return f"{self.name}({', '.join(self.args)})"

    @classmethod
    def parse(cls, text: str) -> Action:
        """Parse `place(tomato1, fridge1::space1)`."""
        match = _ACTION_TEXT.match(text)
        if not match:
            raise ValueError(f"cannot parse action {text!r}; expected e.g. 'pick(tomato1)'")
        name = ActionName(match.group(1))
        args = tuple(a.strip() for a in match.group(2).split(",") if a.strip())
        if len(args) != ARITY[name]:
            raise ValueError(f"{name} takes {ARITY[name]} argument(s), got {len(args)}: {text!r}")
        return cls(name=name, args=args)


def next_place(actions: Sequence[Action], item: str, index: int) -> str | None:
    """The region of the first place of `item` after action `index`, or None."""
    for later in actions[index + 1 :]:
        if later.name == ActionName.PLACE and later.args[0] == item:
            return later.args[1]
    return None


class TaskPlan(Frozen):
    actions: tuple[Action, ...] = Field(max_length=MAX_PLAN_ACTIONS)

    def __str__(self) -> str:
        return " ".join(str(a) for a in self.actions)

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def skeleton(self) -> str:
        """A stable key for the plan (its text form)."""
        return str(self)

    @classmethod
    def parse(cls, text: str) -> TaskPlan:
        """Parse `pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)`."""
        pieces = re.findall(r"[a-z]+\([^()]*\)", text)
        return cls(actions=tuple(Action.parse(p) for p in pieces))
