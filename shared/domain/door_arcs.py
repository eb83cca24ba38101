"""Where a pull takes a door's handle, and how near that comes to the door's neighbours.

A pull opens a door from where it stands to at least `opening_floor`, the robot holding
the handle and walking its arc. Where another door of the same body stands open near that
arc, the robot following the handle meets it: the commonest way a fridge-to-fridge pull
fails (the arm or base against a sibling door opened by an earlier pull, or standing part
open). Which siblings are open depends on the plan's order, and neither a door's pose nor
its image says how near they come. `pull_clearance` measures it in the top view, from the
scene alone: the least distance from the handle's path (from where the door stands to its
opening floor) to the open siblings' panels, each where the plan leaves it (at its own
opening floor once pulled). A shut sibling lies in the body's front, behind the handle's
path, and is not counted: in the fridge-to-fridge dataset a pull whose refinement failed
against a sibling door came nearer the open ones than the pulls of feasible plans did,
where the nearest shut one says nothing (`bench/pull_clearance.py`, docs/model.md).

It is a projection onto the floor: heights are left out, so an open door above or below
the handle's path (a three-door fridge's upper door over its lower left one) reads as
near it, as it is to the robot's arm and body, which stand the whole height of the front.
The doors here hinge on vertical axes (the scene's poses are yaw-only), so panels and
handles project exactly; a door on another axis is not measured (`FAR`). How far the
robot reaches past the handle is for whoever reads the distance (the model). A door the
plan pulls a second time is taken from where the scene has it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from shared.schemas import Action, ActionName, Pose
from shared.schemas.geometry import Box
from shared.schemas.scene import Body, Link

MIN_OPENING = 1.2  # rad: a pull opens a door at least this far (or 0.5 rad past where it is)
ARC_POINTS = 8  # handle positions along the arc, its ends included
SHUT = 0.05  # rad: a sibling standing open less than this lies in the front, in no one's way
FAR = 1.0  # metres: a clearance at or past this is reported as this (nothing near)
VERTICAL = 0.99  # a hinge axis with at least this much of z is vertical


def opening_floor(angle: float, upper: float) -> float:
    """The least angle a pull opens a door standing at `angle` to (draws go from there to
    the door's `upper` limit)."""
    return min(upper, max(angle + 0.5, MIN_OPENING))


def hinge_frame(body: Body, door: Link, angle: float) -> Pose:
    """The world frame of a door's hinge with the door at `angle`."""
    turn = angle if door.joint.axis[2] >= 0 else -angle
    return body.pose.compose(door.joint.origin).compose(Pose(yaw=turn))


def handle_xy(body: Body, door: Link, angle: float) -> tuple[float, float]:
    """The top-view position of a door's handle bar (its second shape) at `angle`."""
    bar = hinge_frame(body, door, angle).compose(door.shapes[1].pose)
    return bar.x, bar.y


def panel_distance(body: Body, door: Link, angle: float, point: tuple[float, float]) -> float:
    """Top-view distance from `point` to a door's panel (its first shape) at `angle`."""
    panel = door.shapes[0]
    if not isinstance(panel, Box):
        return FAR
    frame = hinge_frame(body, door, angle).compose(panel.pose)
    dx, dy = point[0] - frame.x, point[1] - frame.y
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    u, v = c * dx + s * dy, -s * dx + c * dy  # the point in the panel's frame
    hx, hy = panel.half_extents[0], panel.half_extents[1]
    return math.hypot(max(abs(u) - hx, 0.0), max(abs(v) - hy, 0.0))


def vertical(door: Link) -> bool:
    return abs(door.joint.axis[2]) >= VERTICAL * math.hypot(*door.joint.axis)


def siblings(body: Body, door: Link) -> list[Link]:
    """The body's other doors."""
    return [d for d in body.doors if d.name != door.name]


def pull_clearance(body: Body, door: Link, pulled: Iterable[str] = ()) -> float:
    """How near the handle's path, from where `door` stands to its opening floor, comes to
    its open siblings' panels (metres, at most `FAR`): each sibling where the scene has it,
    or at its own opening floor when it is in `pulled` (door names within the body, pulled
    earlier in the plan). `FAR` when no sibling is open, or the door has no handle or is
    not hinged vertically (a sibling not hinged vertically is left out)."""
    if len(door.shapes) < 2 or not vertical(door):
        return FAR
    pulled = set(pulled)
    start = door.joint.position
    end = opening_floor(start, door.joint.upper)
    path = [
        handle_xy(body, door, start + (end - start) * t / (ARC_POINTS - 1))
        for t in range(ARC_POINTS)
    ]
    nearest = FAR
    for other in siblings(body, door):
        if not vertical(other):
            continue
        angle = other.joint.position
        if other.name in pulled:
            angle = opening_floor(angle, other.joint.upper)
        elif angle < SHUT:
            continue
        nearest = min(nearest, *(panel_distance(body, other, angle, p) for p in path))
    return nearest


def pulls_before(actions: Iterable[Action]) -> dict[int, tuple[str, frozenset[str]]]:
    """Each pull of a plan by its index: its door (`body::door`) and the other doors of its
    body the plan pulled before it (names within the body, as `pull_clearance` takes)."""
    out: dict[int, tuple[str, frozenset[str]]] = {}
    pulled: dict[str, set[str]] = {}
    for i, action in enumerate(actions):
        if action.name != ActionName.PULL or not action.args:
            continue
        door = action.args[0]
        body, _, name = door.partition("::")
        seen = pulled.setdefault(body, set())
        out[i] = (door, frozenset(seen - {name}))
        seen.add(name)
    return out
