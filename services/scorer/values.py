"""Continuous values as typed tuples normalised to [-1, 1] (door angles to [0, 1]).

Positions (x, y, z of a pose, x, y of a base configuration) are normalised against the
scene's world box (`scene.bounds`); yaws are wrapped to [-pi, pi] and divided by pi; a
door angle is divided by its joint's upper limit. The normalised tuple is zero-padded into
one vector of sum(lengths) numbers and prefixed with a one-hot of its type (paper Sec. IV).

Sizes (`Extent` literals, `pigi train --sizes`) came later: their flag and numbers follow
those VALUE_DIM, so a vector's first VALUE_DIM numbers are what models before them read
(`PigiConfig.value_dim`). Each extent is on a log scale, 1 cm to 3 m onto [0, 1]: an item,
a door and a table differ by tens of times, and each matters at its own scale. A pull's
clearance (`pigi train --clearances`, `shared/domain/door_arcs.py`) came after them: its
flag and its metres over `FAR` follow the sizes' numbers.
"""

from __future__ import annotations

import math

import numpy as np

from shared.domain.door_arcs import FAR
from shared.schemas import Literal, Scene, Value, ValueKind
from shared.schemas.literals import VALUE_LENGTH

KINDS = [ValueKind.POSE, ValueKind.ANGLE, ValueKind.BCONF]
OFFSETS = {k: sum(VALUE_LENGTH[j] for j in KINDS[:i]) for i, k in enumerate(KINDS)}
VALUE_DIM = len(KINDS) + sum(VALUE_LENGTH[k] for k in KINDS)  # 3 + 8 = 11
SIZED_VALUE_DIM = VALUE_DIM + 1 + VALUE_LENGTH[ValueKind.SIZE]  # a size's flag, then 3
CLEARED_VALUE_DIM = SIZED_VALUE_DIM + 2  # a pull's clearance: its flag, then 1
SIZE_RANGE = (0.01, 3.0)  # metres: the extents the log scale maps onto [0, 1]

NORMALISATION = {
    "positions": "2 * (v - lower) / (upper - lower) - 1 against scene.bounds, clipped",
    "yaw": "wrapped to [-pi, pi], divided by pi",
    "angle": "divided by the door joint's upper limit, clipped to [0, 1]",
    "layout": f"one-hot over {[str(k) for k in KINDS]} then the padded tuple ({VALUE_DIM})",
    "size": f"after those, a size flag and log(extent / {SIZE_RANGE[0]} m) / "
    f"log({SIZE_RANGE[1]} / {SIZE_RANGE[0]}), clipped to [0, 1] ({SIZED_VALUE_DIM})",
    "clearance": f"after those, a clearance flag and metres / {FAR} m, clipped to [0, 1] "
    f"({CLEARED_VALUE_DIM})",
}


def _pos(v: float, lo: float, hi: float) -> float:
    return float(np.clip(2.0 * (v - lo) / max(hi - lo, 1e-9) - 1.0, -1.0, 1.0))


def _yaw(v: float) -> float:
    return math.atan2(math.sin(v), math.cos(v)) / math.pi


def _size(extent: float) -> float:
    small, large = SIZE_RANGE
    return float(np.clip(math.log(max(extent, small) / small) / math.log(large / small), 0, 1))


def door_limits(scene: Scene) -> dict[str, float]:
    """Each door's upper joint limit by planning name (`fridge1::door1`)."""
    return {f"{b.name}::{d.name}": d.joint.upper for b in scene.bodies for d in b.doors}


def normalise(value: Value, scene: Scene, upper: float | None = None) -> list[float]:
    lo, hi = scene.bounds.lower, scene.bounds.upper
    v = value.values
    if value.kind == ValueKind.POSE:
        return [
            _pos(v[0], lo[0], hi[0]),
            _pos(v[1], lo[1], hi[1]),
            _pos(v[2], lo[2], hi[2]),
            _yaw(v[3]),
        ]
    if value.kind == ValueKind.BCONF:
        return [_pos(v[0], lo[0], hi[0]), _pos(v[1], lo[1], hi[1]), _yaw(v[2])]
    if value.kind == ValueKind.SIZE:
        return [_size(e) for e in v]
    return [float(np.clip(v[0] / upper, 0.0, 1.0)) if upper else 0.0]


def value_vector(value: Value, scene: Scene, literal: Literal | None = None) -> np.ndarray:
    """The one-hot-typed, zero-padded feature vector of one value (CLEARED_VALUE_DIM long;
    a model without sizes reads the first VALUE_DIM)."""
    upper = None
    if value.kind == ValueKind.ANGLE and literal is not None:
        limits = door_limits(scene)
        upper = next((limits[a] for a in literal.objects if a in limits), None)
    out = np.zeros(CLEARED_VALUE_DIM, dtype=np.float32)
    if value.kind == ValueKind.SIZE:
        out[VALUE_DIM] = 1.0
        start = VALUE_DIM + 1
    else:
        out[KINDS.index(value.kind)] = 1.0
        start = len(KINDS) + OFFSETS[value.kind]
    numbers = normalise(value, scene, upper)
    out[start : start + len(numbers)] = numbers
    return out


def clearance_vector(metres: float) -> np.ndarray:
    """The feature vector of a pull's clearance (`door_arcs.pull_clearance`), laid out as
    `value_vector`'s are."""
    out = np.zeros(CLEARED_VALUE_DIM, dtype=np.float32)
    out[SIZED_VALUE_DIM] = 1.0
    out[SIZED_VALUE_DIM + 1] = float(np.clip(metres / FAR, 0.0, 1.0))
    return out
