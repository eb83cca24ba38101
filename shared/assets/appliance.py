"""Appliances of the kitchen row: dishwashers and ovens. Fixed fronts (nothing opens,
nothing is stored): a box with a door panel, a control strip with knobs and, for most, a
bar handle. The counter over an oven is its cooktop, where the pot stands.

Body frame: origin at the bottom centre, the front facing +x. A kitchen row fixes depth
and height; the width is the variant's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Pose, Shape
from shared.schemas.scene import AssetRef, Body, Category

PANEL = 0.02  # how far the door panel and the control strip stand proud of the box
HANDLE_STANDOFF = 0.035


@dataclass(frozen=True)
class ApplianceAsset:
    id: str
    label: str
    kind: str  # dishwasher, oven
    width: Range
    rgb: tuple[float, float, float]
    bar_handle: bool = True
    knobs: int = 0

    @property
    def category(self) -> Category:
        return Category(self.kind)

    def sample_params(self, rng: np.random.Generator) -> dict:
        return {"width": uniform(rng, self.width), "depth": 0.58, "height": 0.84}

    def build(self, name: str, params: dict, pose: Pose, rng: np.random.Generator) -> Body:
        return Body(
            name=name,
            category=self.category,
            asset=AssetRef(id=self.id, params={"label": self.label, **params}),
            pose=pose,
            shapes=self.shapes(params),
            rgba=jitter_rgba(rng, self.rgb, amount=0.03),
        )

    def shapes(self, p: dict) -> list[Shape]:
        w, d, h = p["width"], p["depth"], p["height"]
        front = d / 2 + PANEL / 2
        strip = 0.08  # the control strip's height, at the top
        # An oven has a drawer below its door; a dishwasher's door reaches the kick plate.
        door_bottom = 0.2 if self.kind == "oven" else 0.1
        door_top = h - strip - 0.01
        shapes: list[Shape] = [
            Box(half_extents=(d / 2, w / 2, h / 2), pose=Pose(z=h / 2)),
            Box(
                half_extents=(PANEL / 2, w / 2 - 0.01, (door_top - door_bottom) / 2),
                pose=Pose(x=front, z=(door_top + door_bottom) / 2),
            ),
            Box(
                half_extents=(PANEL / 2, w / 2 - 0.01, strip / 2 - 0.005),
                pose=Pose(x=front, z=h - strip / 2),
            ),
        ]
        if self.kind == "oven":
            shapes.append(
                Box(half_extents=(PANEL / 2, w / 2 - 0.01, 0.07), pose=Pose(x=front, z=0.11))
            )
        for k in range(self.knobs):
            y = (k - (self.knobs - 1) / 2) * min(0.09, (w - 0.12) / max(self.knobs - 1, 1))
            shapes.append(
                Box(
                    half_extents=(0.01, 0.014, 0.014),
                    pose=Pose(x=d / 2 + PANEL + 0.01, y=y, z=h - strip / 2),
                )
            )
        if self.bar_handle:
            z = door_top - 0.05
            span = 0.35 * w
            shapes.append(
                Box(
                    half_extents=(0.008, span, 0.008),
                    pose=Pose(x=d / 2 + PANEL + HANDLE_STANDOFF, z=z),
                )
            )
            shapes += [
                Box(
                    half_extents=(HANDLE_STANDOFF / 2, 0.006, 0.006),
                    pose=Pose(x=d / 2 + PANEL + HANDLE_STANDOFF / 2, y=s * (span - 0.01), z=z),
                )
                for s in (-1, 1)
            ]
        return shapes


STEEL, WHITE, BLACK, WOOD, RED = (
    (0.74, 0.75, 0.77),
    (0.94, 0.94, 0.93),
    (0.14, 0.14, 0.15),
    (0.7, 0.55, 0.38),
    (0.75, 0.15, 0.12),
)

DISHWASHERS: dict[str, ApplianceAsset] = {
    a.id: a
    for a in [
        ApplianceAsset("dishwasher-01", "steel dishwasher", "dishwasher", (0.58, 0.6), STEEL),
        ApplianceAsset("dishwasher-02", "white dishwasher", "dishwasher", (0.58, 0.6), WHITE),
        ApplianceAsset("dishwasher-03", "black dishwasher", "dishwasher", (0.58, 0.6), BLACK),
        ApplianceAsset(
            "dishwasher-04", "panelled dishwasher", "dishwasher", (0.58, 0.6), WOOD, False
        ),
        ApplianceAsset("dishwasher-05", "slim dishwasher", "dishwasher", (0.44, 0.46), STEEL),
    ]
}

OVENS: dict[str, ApplianceAsset] = {
    a.id: a
    for a in [
        ApplianceAsset("oven-01", "steel range", "oven", (0.58, 0.62), STEEL, knobs=4),
        ApplianceAsset("oven-02", "white range", "oven", (0.58, 0.62), WHITE, knobs=4),
        ApplianceAsset("oven-03", "black range", "oven", (0.58, 0.62), BLACK, knobs=5),
        ApplianceAsset("oven-04", "retro range", "oven", (0.6, 0.66), RED, knobs=5),
        ApplianceAsset("oven-05", "wide range", "oven", (0.74, 0.78), STEEL, knobs=6),
    ]
}
