"""Literals: a predicate applied to objects, constants (`@food`) and continuous values.

These are what PIGINet reads (the paper's Table I): `Supported(tomato1, table2, p0)` with
p0 = (x, y, z, yaw), `AtPosition(fridge1::door1, a0)`, `IsJointTo(fridge1::door1, fridge1)`,
`IsType(tomato1, @food)`.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

from pydantic import Field, model_validator

from shared.schemas.geometry import Coordinate, Frozen
from shared.schemas.limits import MAX_ARGS, MAX_NAME, MAX_REF


class ValueKind(StrEnum):
    POSE = "pose"  # (x, y, z, yaw)
    ANGLE = "angle"  # (theta,) of a door joint
    BCONF = "bconf"  # robot base (x, y, yaw)
    SIZE = "size"  # (x, y, z) extents of a part in its own frame, metres


VALUE_LENGTH = {ValueKind.POSE: 4, ValueKind.ANGLE: 1, ValueKind.BCONF: 3, ValueKind.SIZE: 3}


class Value(Frozen):
    """A typed continuous value, named like the paper (p0, a0, q0)."""

    id: str = Field(pattern=r"^[a-z][0-9]+$", max_length=MAX_NAME)
    kind: ValueKind
    values: tuple[Coordinate, ...] = Field(max_length=max(VALUE_LENGTH.values()))

    @model_validator(mode="after")
    def _check_length(self) -> Value:
        expected = VALUE_LENGTH[self.kind]
        if len(self.values) != expected:
            raise ValueError(f"a {self.kind} value has {expected} numbers, got {len(self.values)}")
        return self


Arg = Annotated[str, Field(max_length=MAX_REF)] | Value


class Literal(Frozen):
    predicate: str = Field(pattern=r"^[A-Z][A-Za-z]*$", max_length=MAX_NAME)
    args: tuple[Arg, ...] = Field((), max_length=MAX_ARGS)

    def __str__(self) -> str:
        parts = [a.id if isinstance(a, Value) else a for a in self.args]
        return f"{self.predicate}({', '.join(parts)})"

    @property
    def objects(self) -> tuple[str, ...]:
        """The object arguments (not constants, not values)."""
        return tuple(a for a in self.args if isinstance(a, str) and not a.startswith("@"))
