"""Names: planning objects in PDDL spelling and back (`fridge1::door1` <-> `fridge1__door1`)."""

from __future__ import annotations

SEPARATOR = "::"
PDDL_SEPARATOR = "__"


def to_pddl(name: str) -> str:
    return name.replace(SEPARATOR, PDDL_SEPARATOR)


def from_pddl(name: str) -> str:
    return name.lower().replace(PDDL_SEPARATOR, SEPARATOR)
