"""Which pixels belong to which planning object: objects to (body id, link index) segments.

PyBullet's segmentation mask with `ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX` stores
`body_id + ((link_index + 1) << 24)` per pixel (-1 where no body is seen). The mapping:

- a movable (`tomato1`)             -> its body's base link and any non-door links;
- a surface (`table1`)              -> the body carrying the surface, base and non-door links;
- a storage space (`fridge1::space1`) -> the carcass: the fridge's base link and any
  non-door links (the interior itself is empty space, the carcass is what is seen of it);
- a door (`fridge1::door1`)         -> that one link of the fridge, so doors are segments of
  their own, apart from their fridge.

The robot is never a planning object (and is not rendered at all).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from shared.schemas.scene import RegionKind, Scene

LINK_SHIFT = 24
BODY_MASK = (1 << LINK_SHIFT) - 1


class ObjectKind(StrEnum):
    MOVABLE = "movable"
    SURFACE = "surface"
    SPACE = "space"
    DOOR = "door"


@dataclass(frozen=True)
class Segment:
    """A planning object and the (body id, link index) pairs whose pixels are it."""

    name: str
    kind: ObjectKind
    body: str
    parts: tuple[tuple[int, int], ...]

    def mask_values(self) -> list[int]:
        return [mask_value(body_id, link) for body_id, link in self.parts]

    def pixels(self, mask: np.ndarray) -> np.ndarray:
        """Boolean HxW image: where the mask shows this object."""
        # a few equality tests beat np.isin's sort at one to three values
        values = self.mask_values()
        out = mask == values[0]
        for value in values[1:]:
            out |= mask == value
        return out

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind.value,
            "body": self.body,
            "parts": [{"body_id": b, "link_index": i} for b, i in self.parts],
        }


def mask_value(body_id: int, link_index: int) -> int:
    return body_id + ((link_index + 1) << LINK_SHIFT)


def decode(value: int) -> tuple[int, int]:
    """(body id, link index) of one mask value (value must not be -1, the background)."""
    return value & BODY_MASK, (value >> LINK_SHIFT) - 1


def plan_segments(
    scene: Scene, body_ids: dict[str, int], link_indices: dict[tuple[str, str], int]
) -> list[Segment]:
    """Every planning object of the scene with its segment, in a stable order:
    movables, surfaces, spaces, doors (each in scene order)."""

    def carcass(name: str) -> tuple[tuple[int, int], ...]:
        body = scene.body(name)
        links = [link_indices[(name, ln.name)] for ln in body.links if not ln.is_door]
        return tuple((body_ids[name], i) for i in [-1, *links])

    segments = [
        Segment(name, ObjectKind.MOVABLE, name, carcass(name)) for name in scene.movable_names()
    ]
    for kind, object_kind in (
        (RegionKind.SURFACE, ObjectKind.SURFACE),
        (RegionKind.SPACE, ObjectKind.SPACE),
    ):
        segments += [
            Segment(r.name, object_kind, r.body, carcass(r.body))
            for r in scene.regions
            if r.kind == kind
        ]
    for body in scene.bodies:
        for door in body.doors:
            part = (body_ids[body.name], link_indices[(body.name, door.name)])
            segments.append(
                Segment(f"{body.name}::{door.name}", ObjectKind.DOOR, body.name, (part,))
            )
    return segments
