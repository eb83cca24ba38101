"""Tables and counters: the surfaces. Body frame origin is the floor centre; the top
face is at z = height, its extents along the body's x (depth) and y (width)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Cylinder, Pose, Shape
from shared.schemas.scene import AssetRef, Body, Category, Region, RegionKind

TOP_THICKNESS = 0.04


@dataclass(frozen=True)
class TableAsset:
    id: str
    label: str
    legs: str  # four, pedestal, panels, solid
    height: Range
    width: Range
    depth: Range
    rgb: tuple[float, float, float]

    def sample_params(self, rng: np.random.Generator) -> dict[str, float]:
        return {
            "height": uniform(rng, self.height),
            "width": uniform(rng, self.width),
            "depth": uniform(rng, self.depth),
        }

    def build(
        self, name: str, params: dict, pose: Pose, rng: np.random.Generator
    ) -> tuple[Body, Region]:
        h, w, d = params["height"], params["width"], params["depth"]
        body = Body(
            name=name,
            category=Category.TABLE,
            asset=AssetRef(id=self.id, params={"label": self.label, "legs": self.legs, **params}),
            pose=pose,
            shapes=[
                Box(
                    half_extents=(d / 2, w / 2, TOP_THICKNESS / 2),
                    pose=Pose(z=h - TOP_THICKNESS / 2),
                ),
                *self._supports(h - TOP_THICKNESS, w, d),
            ],
            rgba=jitter_rgba(rng, self.rgb),
        )
        top = Region(
            name=name,
            kind=RegionKind.SURFACE,
            body=name,
            box_pose=Pose(z=h),
            half_extents=(d / 2, w / 2, 0.0),
        )
        return body, top

    def _supports(self, leg_h: float, w: float, d: float) -> list[Shape]:
        mid = Pose(z=leg_h / 2)
        match self.legs:
            case "four":
                inset = 0.05
                return [
                    Box(
                        half_extents=(0.025, 0.025, leg_h / 2),
                        pose=Pose(x=sx * (d / 2 - inset), y=sy * (w / 2 - inset), z=leg_h / 2),
                    )
                    for sx in (-1, 1)
                    for sy in (-1, 1)
                ]
            case "pedestal":
                return [
                    Cylinder(radius=0.06, length=leg_h, pose=mid),
                    Cylinder(radius=min(d, w) / 3, length=0.03, pose=Pose(z=0.015)),
                ]
            case "panels":
                return [
                    Box(
                        half_extents=(d / 2 - 0.03, 0.02, leg_h / 2),
                        pose=Pose(y=sy * (w / 2 - 0.05), z=leg_h / 2),
                    )
                    for sy in (-1, 1)
                ]
            case "solid":
                return [Box(half_extents=(d / 2 - 0.02, w / 2 - 0.02, leg_h / 2), pose=mid)]
        raise ValueError(f"unknown leg style {self.legs!r}")


def _t(i: int, label: str, legs: str, height: Range, width: Range, depth: Range, rgb) -> TableAsset:
    return TableAsset(f"table-{i:02d}", label, legs, height, width, depth, rgb)


TABLES: dict[str, TableAsset] = {
    a.id: a
    for a in [
        _t(1, "oak dining table", "four", (0.6, 0.75), (1.0, 1.4), (0.6, 0.8), (0.6, 0.42, 0.25)),
        _t(2, "low coffee table", "four", (0.3, 0.45), (0.9, 1.2), (0.5, 0.7), (0.35, 0.25, 0.18)),
        _t(3, "white desk", "panels", (0.65, 0.78), (1.0, 1.5), (0.55, 0.75), (0.92, 0.92, 0.9)),
        _t(4, "bar table", "pedestal", (0.8, 0.9), (0.7, 0.9), (0.6, 0.8), (0.2, 0.2, 0.22)),
        _t(5, "kitchen counter", "solid", (0.8, 0.9), (1.0, 1.6), (0.6, 0.75), (0.55, 0.55, 0.58)),
        _t(6, "side cabinet", "solid", (0.45, 0.6), (0.8, 1.1), (0.5, 0.65), (0.7, 0.55, 0.4)),
        _t(7, "bench", "panels", (0.35, 0.5), (1.1, 1.6), (0.5, 0.6), (0.5, 0.3, 0.2)),
        _t(8, "work table", "four", (0.7, 0.85), (1.2, 1.6), (0.65, 0.85), (0.45, 0.5, 0.55)),
        _t(
            9,
            "round-base table",
            "pedestal",
            (0.5, 0.7),
            (0.8, 1.0),
            (0.65, 0.85),
            (0.8, 0.75, 0.6),
        ),
        _t(10, "island", "solid", (0.85, 0.9), (1.2, 1.6), (0.7, 0.9), (0.3, 0.35, 0.4)),
        _t(11, "picnic table", "four", (0.5, 0.65), (1.0, 1.5), (0.6, 0.8), (0.55, 0.65, 0.35)),
    ]
}
