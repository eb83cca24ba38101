"""Bounding spheres of scene parts, computed from the schema alone.

Presets place cameras before any world is built (the camera is part of the cache key), so
they need object extents without PyBullet. A box is bounded by its 8 corners, other
shapes by a sphere; a link by its shapes at joint angles sampled over its range, so an
open (or opening) door stays in view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from shared.schemas.geometry import Box, Capsule, Cylinder, Pose, Shape, Sphere, Vec3
from shared.schemas.scene import Body, Link


@dataclass(frozen=True)
class Ball:
    centre: Vec3
    radius: float


def shape_radius(shape: Shape) -> float:
    """Radius of a sphere about the shape's own origin that contains it."""
    match shape:
        case Box(half_extents=h):
            return math.sqrt(sum(v * v for v in h))
        case Cylinder(radius=r, length=ln):
            return math.hypot(r, ln / 2)
        case Capsule(radius=r, length=ln):
            return r + ln / 2
        case Sphere(radius=r):
            return r
    raise TypeError(f"unknown shape {shape!r}")


def _link_frame(body: Body, link: Link) -> Pose:
    """The link's joint frame in world, following parents (at joint angle zero)."""
    chain = [link]
    by_name = {ln.name: ln for ln in body.links}
    while chain[-1].parent is not None:
        chain.append(by_name[chain[-1].parent])
    pose = body.pose
    for ln in reversed(chain):
        pose = pose.compose(ln.joint.origin)
    return pose


def shape_balls(pose: Pose, shape: Shape) -> list[Ball]:
    """Balls containing `shape` placed at `pose`: a box's 8 corners exactly (boxes are most
    of a scene, and a sphere round a table top is far too big), else one sphere."""
    frame = pose.compose(shape.pose)
    if isinstance(shape, Box):
        # `frame.compose(corner).position` for each corner, without a Pose per corner (a
        # scene has thousands: the crops' cameras are placed per problem, beside K*)
        hx, hy, hz = shape.half_extents
        c, s = math.cos(frame.yaw), math.sin(frame.yaw)
        return [
            Ball((frame.x + c * dx - s * dy, frame.y + s * dx + c * dy, frame.z + dz), 0.0)
            for dx in (-hx, hx)
            for dy in (-hy, hy)
            for dz in (-hz, hz)
        ]
    return [Ball(frame.position, shape_radius(shape))]


def base_balls(body: Body) -> list[Ball]:
    """Balls containing the base shapes of `body`, in world coordinates."""
    return [ball for s in body.shapes for ball in shape_balls(body.pose, s)]


def link_balls(body: Body, link: Link, samples: int = 7) -> list[Ball]:
    """Balls containing the link at joint angles sampled over its range (doors swing about
    a vertical axis; a camera framed on these keeps an open door in view)."""
    frame = _link_frame(body, link)
    joint = link.joint
    angles = {joint.position}
    if joint.type == "revolute":
        step = (joint.upper - joint.lower) / max(samples - 1, 1)
        angles |= {joint.lower + k * step for k in range(samples)}
    balls: list[Ball] = []
    for angle in sorted(angles):
        turned = frame.compose(Pose(yaw=joint.axis[2] * angle))
        balls += [ball for s in link.shapes for ball in shape_balls(turned, s)]
    return balls
