"""The initial-state literals PIGINet reads, with their continuous values (paper Table I).

Objects are named as in plans (`fridge1::door1`); constants start with `@`; values are
numbered per kind in order of appearance (p0, p1, a0, q0), so the same problem always
gives the same literals.
"""

from __future__ import annotations

from collections import defaultdict

from shared.domain.extents import body_extent, link_extent, region_extent
from shared.domain.passages import shut_passages
from shared.domain.relations import holds, locate
from shared.schemas import Category, Literal, Pose, Problem, RegionKind, Value, ValueKind
from shared.schemas.scene import Body, Link

_PREFIX = {ValueKind.POSE: "p", ValueKind.ANGLE: "a", ValueKind.BCONF: "q", ValueKind.SIZE: "s"}


class _Values:
    def __init__(self) -> None:
        self.counts: defaultdict[ValueKind, int] = defaultdict(int)

    def new(self, kind: ValueKind, values: tuple[float, ...]) -> Value:
        index = self.counts[kind]
        self.counts[kind] += 1
        return Value(id=f"{_PREFIX[kind]}{index}", kind=kind, values=values)


def init_literals(
    problem: Problem, door_poses: bool = False, shuts: bool = False, sizes: bool = False
) -> list[Literal]:
    """The literals of the problem's initial state. With `door_poses`, each door also gets
    `AtPose(door, p)`: where its panel's centre is when shut (see `door_frame`), so a
    door can be told from its neighbours by where it covers the front (left or right,
    lower or upper) without reading that off its image. With `shuts`, `Shuts(door,
    space)` names each door that, shut, covers the front of a space the goal's item goes
    into or comes out of, where it passes (`passages.py`). With `sizes`, every body, door
    and region also gets `Extent(name, s)`: its extents in its own frame (`extents.py`),
    which its image, a crop scaled to fit it, does not say."""
    scene = problem.scene
    values = _Values()
    out: list[Literal] = [Literal(predicate="HandEmpty")]
    out.append(Literal(predicate="AtBConf", args=(values.new(ValueKind.BCONF, scene.robot.base),)))
    for body in scene.bodies:
        out.append(Literal(predicate="IsType", args=(body.name, f"@{body.category}")))
        pose = values.new(ValueKind.POSE, body.pose.as_tuple())
        if sizes:
            out.append(_extent(values, body.name, body_extent(body)))
        if body.movable:
            out.append(Literal(predicate="Graspable", args=(body.name,)))
            region = locate(scene, body.name)
            if region is not None:
                relation = "Contained" if region.kind == RegionKind.SPACE else "Supported"
                out.append(Literal(predicate=relation, args=(body.name, region.name, pose)))
            else:
                out.append(Literal(predicate="AtPose", args=(body.name, pose)))
        else:
            support = locate_static(problem, body.name)
            if support is not None:
                out.append(Literal(predicate="Supported", args=(body.name, support, pose)))
            else:
                out.append(Literal(predicate="AtPose", args=(body.name, pose)))
        for door in body.doors:
            name = f"{body.name}::{door.name}"
            out.append(Literal(predicate="IsType", args=(name, "@door")))
            out.append(Literal(predicate="IsJointTo", args=(name, body.name)))
            angle = values.new(ValueKind.ANGLE, (door.joint.position,))
            out.append(Literal(predicate="AtPosition", args=(name, angle)))
            if door_poses:
                panel = values.new(ValueKind.POSE, door_frame(body, door).as_tuple())
                out.append(Literal(predicate="AtPose", args=(name, panel)))
            if sizes:
                out.append(_extent(values, name, link_extent(door)))
    for region in scene.regions:
        if region.kind == RegionKind.SURFACE:
            out.append(Literal(predicate="Surface", args=(region.name,)))
        else:
            out.append(Literal(predicate="Space", args=(region.name,)))
            out.append(Literal(predicate="IsPartOf", args=(region.name, region.body)))
        if sizes:
            out.append(_extent(values, region.name, region_extent(region)))
    if shuts:
        out += [Literal(predicate="Shuts", args=pair) for pair in shut_passages(problem)]
    return out


def _extent(values: _Values, name: str, size: tuple[float, float, float]) -> Literal:
    return Literal(predicate="Extent", args=(name, values.new(ValueKind.SIZE, size)))


def door_frame(body: Body, door: Link) -> Pose:
    """The world pose of a door panel's centre (its first shape) with the door shut."""
    panel = door.shapes[0].pose if door.shapes else Pose()
    return body.pose.compose(door.joint.origin).compose(panel)


def locate_static(problem: Problem, body: str) -> str | None:
    """The surface a piece of furniture (a fridge) stands on, if any."""
    scene = problem.scene
    if scene.body(body).category == Category.TABLE:
        return None
    for region in scene.regions:
        if (
            region.kind == RegionKind.SURFACE
            and region.body != body
            and holds(scene, region, scene.body(body).pose.position)
        ):
            return region.name
    return None
