"""How big a part is: the extents of its shapes' box in its own frame.

The model sees an object through a crop scaled to fit it, so its images say nothing of its
size: a fridge 45 cm wide and one 58 cm wide, or a table that reaches 30 cm past a fridge
and one that ends at its door, crop alike. `Extent` literals (`literals.init_literals`)
carry the size instead. Shape poses turn about z only, so a box's footprint is its
corners turned and a cylinder's, sphere's or capsule's its radius round.
"""

from __future__ import annotations

import math

from shared.schemas.geometry import Box, Capsule, Cylinder, Shape, Sphere
from shared.schemas.scene import Body, Link, Region

Size = tuple[float, float, float]


def _bounds(shape: Shape) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The lower and upper corners of a shape's box in its parent's frame."""
    p = shape.pose
    match shape:
        case Box(half_extents=(hx, hy, hz)):
            c, s = abs(math.cos(p.yaw)), abs(math.sin(p.yaw))
            half = (c * hx + s * hy, s * hx + c * hy, hz)
        case Sphere(radius=r):
            half = (r, r, r)
        case Cylinder(radius=r, length=length):
            half = (r, r, length / 2)
        case Capsule(radius=r, length=length):
            half = (r, r, length / 2 + r)
    centre = (p.x, p.y, p.z)
    return (
        tuple(c - h for c, h in zip(centre, half, strict=True)),
        tuple(c + h for c, h in zip(centre, half, strict=True)),
    )


def shapes_extent(shapes: list[Shape]) -> Size:
    """The extents (x, y, z) of the box round `shapes`, in their frame."""
    corners = [_bounds(s) for s in shapes]
    return tuple(  # type: ignore[return-value]
        max(hi[i] for _, hi in corners) - min(lo[i] for lo, _ in corners) for i in range(3)
    )


def body_extent(body: Body) -> Size:
    """A body's own shapes (a fridge's carcass; its doors are parts of their own)."""
    return shapes_extent(list(body.shapes))


def link_extent(link: Link) -> Size:
    """A part's shapes (a door's panel and its handle)."""
    return shapes_extent(list(link.shapes))


def region_extent(region: Region) -> Size:
    return tuple(2 * h for h in region.half_extents)  # type: ignore[return-value]
