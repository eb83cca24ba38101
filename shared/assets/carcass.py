"""Carcasses: an open-fronted box with an interior storage space, shelves for some
variants, and 1 to 3 revolute doors hinged on either side. Fridges and kitchen cabinets
(base, wall and tall) are all carcasses; they differ in category, proportions, where a
door's handle sits and how far a door opens.

Body frame: origin at the bottom centre, the open front facing +x. Each door is a link
whose frame sits on its hinge line at the front plane; a positive joint angle swings the
door outwards (the axis sign depends on the hinge side). Doors are built closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Pose, Shape
from shared.schemas.scene import (
    AssetRef,
    Body,
    Category,
    Joint,
    Link,
    Region,
    RegionKind,
)

WALL = 0.02
DOOR_THICKNESS = 0.02
HANDLE_STANDOFF = 0.035
SHELF = 0.012

# Door layouts: (bottom fraction of height, height fraction, left-right span) per door.
# spans: "full" covers the width, "left"/"right" cover half of it (seen from the front).
LAYOUTS: dict[str, list[tuple[float, float, str]]] = {
    "single": [(0.0, 1.0, "full")],
    "french": [(0.0, 1.0, "left"), (0.0, 1.0, "right")],
    "stacked": [(0.0, 0.6, "full"), (0.6, 0.4, "full")],
    "triple": [(0.0, 0.62, "left"), (0.0, 0.62, "right"), (0.62, 0.38, "full")],
}


@dataclass(frozen=True)
class CarcassAsset:
    id: str
    label: str
    layout: str
    shelves: int
    width: Range
    depth: Range
    height: Range
    rgb: tuple[float, float, float]
    door_upper: Range = (1.7, 2.3)
    category: Category = Category.CABINET
    # Where the handle of a door that spans the carcass's height sits, as a fraction of
    # the door's height: a fridge's in the middle, a base cabinet's near its top, a wall
    # cabinet's near its bottom (stacked doors keep theirs near the split).
    grip_at: float = 0.5

    @property
    def n_doors(self) -> int:
        return len(LAYOUTS[self.layout])

    def sample_params(self, rng: np.random.Generator) -> dict:
        params: dict = {
            "width": uniform(rng, self.width),
            "depth": uniform(rng, self.depth),
            "height": uniform(rng, self.height),
            "layout": self.layout,
            "shelves": self.shelves,
        }
        # Full-width doors hinge on a random side; half-width doors on their outer edge.
        for i, (_, _, span) in enumerate(LAYOUTS[self.layout], start=1):
            side = span if span != "full" else ("left", "right")[int(rng.integers(2))]
            params[f"door{i}_hinge"] = side
            params[f"door{i}_upper"] = uniform(rng, self.door_upper)
        return params

    def levels(self, params: dict) -> list[tuple[float, float]]:
        """Where items can stand inside: (height of the resting face, free height above)."""
        h = params["height"]
        boards = [
            WALL,
            *(h * k / (self.shelves + 1) + SHELF / 2 for k in range(1, self.shelves + 1)),
        ]
        ceilings = [
            *(h * k / (self.shelves + 1) - SHELF / 2 for k in range(1, self.shelves + 1)),
            h - WALL,
        ]
        return [(z, top - z) for z, top in zip(boards, ceilings, strict=True)]

    def build(
        self, name: str, params: dict, pose: Pose, rng: np.random.Generator
    ) -> tuple[Body, Region]:
        w, d, h = params["width"], params["depth"], params["height"]
        colour = jitter_rgba(rng, self.rgb, amount=0.04)
        body = Body(
            name=name,
            category=self.category,
            asset=AssetRef(id=self.id, params={"label": self.label, **params}),
            pose=pose,
            shapes=self._carcass(w, d, h),
            rgba=colour,
            links=[
                self._door(i, params, bottom, height, span, colour)
                for i, (bottom, height, span) in enumerate(LAYOUTS[self.layout], start=1)
            ],
        )
        inner_depth = d - WALL
        space = Region(
            name=f"{name}::space1",
            kind=RegionKind.SPACE,
            body=name,
            box_pose=Pose(x=WALL / 2, z=h / 2),
            half_extents=(inner_depth / 2, w / 2 - WALL, h / 2 - WALL),
        )
        return body, space

    def _carcass(self, w: float, d: float, h: float) -> list[Shape]:
        shapes: list[Shape] = [
            Box(half_extents=(d / 2, w / 2, WALL / 2), pose=Pose(z=WALL / 2)),
            Box(half_extents=(d / 2, w / 2, WALL / 2), pose=Pose(z=h - WALL / 2)),
            Box(half_extents=(d / 2, WALL / 2, h / 2), pose=Pose(y=w / 2 - WALL / 2, z=h / 2)),
            Box(half_extents=(d / 2, WALL / 2, h / 2), pose=Pose(y=-w / 2 + WALL / 2, z=h / 2)),
            Box(half_extents=(WALL / 2, w / 2, h / 2), pose=Pose(x=-d / 2 + WALL / 2, z=h / 2)),
        ]
        for k in range(1, self.shelves + 1):
            z = h * k / (self.shelves + 1)
            shapes.append(
                Box(
                    half_extents=((d - 2 * WALL) / 2, w / 2 - WALL, SHELF / 2),
                    pose=Pose(x=-WALL / 2, z=z),
                )
            )
        return shapes

    def _door(self, i: int, params: dict, bottom: float, height: float, span: str, rgba) -> Link:
        w, d, h = params["width"], params["depth"], params["height"]
        door_w = w if span == "full" else w / 2
        door_h = h * height - 0.004  # a small gap between stacked doors
        centre_y = {"full": 0.0, "left": -w / 4, "right": w / 4}[span]
        hinge = params[f"door{i}_hinge"]
        # Seen from the front (looking along -x), left is -y.
        sign = -1.0 if hinge == "left" else 1.0
        hinge_y = centre_y + sign * door_w / 2
        toward_free_edge = -sign
        panel = Box(
            half_extents=(DOOR_THICKNESS / 2, door_w / 2, door_h / 2),
            pose=Pose(x=DOOR_THICKNESS / 2, y=toward_free_edge * door_w / 2, z=door_h / 2),
        )
        grip_h = min(0.12, door_h / 3)
        handle_y = toward_free_edge * (door_w - 0.04)
        handle_z = (
            door_h * self.grip_at
            if span != "full" or height == 1.0
            else (0.15 * door_h if bottom > 0 else 0.85 * door_h)
        )
        handle = [
            Box(
                half_extents=(0.008, 0.008, grip_h / 2),
                pose=Pose(x=DOOR_THICKNESS + HANDLE_STANDOFF, y=handle_y, z=handle_z),
            ),
            *(
                Box(
                    half_extents=(HANDLE_STANDOFF / 2, 0.006, 0.006),
                    pose=Pose(
                        x=DOOR_THICKNESS + HANDLE_STANDOFF / 2,
                        y=handle_y,
                        z=handle_z + s * (grip_h / 2 - 0.006),
                    ),
                )
                for s in (-1, 1)
            ),
        ]
        return Link(
            name=f"door{i}",
            joint=Joint(
                type="revolute",
                origin=Pose(x=d / 2, y=hinge_y, z=h * bottom + 0.002),
                axis=(0.0, 0.0, sign),
                lower=0.0,
                upper=params[f"door{i}_upper"],
            ),
            shapes=[panel, *handle],
            rgba=(*(min(1.0, c * 0.95) for c in rgba[:3]), 1.0),
            is_door=True,
        )
