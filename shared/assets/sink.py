"""Sinks: a sink base (a fixed-front unit of the row, open at the top) and its basin, a
body of its own hung in a hole cut into the counter, with a faucet behind it. The basin's
inside is a storage space whose floor lies below the counter.

Frames: both bodies have their origin at the bottom centre and the front facing +x. The
basin's walls reach the counter top; `hole` is the cut in the counter slab, in the sink
base's frame (the slab is centred on the base's y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.carcass import WALL
from shared.assets.counter import Hole
from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Cylinder, Pose, Shape
from shared.schemas.scene import AssetRef, Body, Category, Region, RegionKind

BASIN_WALL = 0.01
FRONT_STRIP = 0.06  # counter left in front of the basin
HOLE_GAP = 0.002  # between the basin's walls and the slab
FAUCET_RADIUS = 0.016
FAUCET_SETBACK = 0.04  # the faucet column's axis behind the basin's back wall
PANEL = 0.02


@dataclass(frozen=True)
class SinkAsset:
    id: str
    label: str
    width: Range
    basin_fraction: float  # the basin's outer width as a fraction of the unit's
    basin_half_depth: Range  # front to back, outer
    bowl: Range  # depth of the bowl, from the counter top to the bottom
    basin_rgb: tuple[float, float, float]
    base_rgb: tuple[float, float, float]

    def sample_params(self, rng: np.random.Generator) -> dict:
        return {
            "width": uniform(rng, self.width),
            "depth": 0.58,
            "height": 0.84,
            "basin_half_depth": uniform(rng, self.basin_half_depth),
            "bowl": uniform(rng, self.bowl),
            "faucet_height": uniform(rng, (0.2, 0.28)),
            "spout": uniform(rng, (0.12, 0.18)),
        }

    def basin_half_width(self, p: dict) -> float:
        return round(min(self.basin_fraction * p["width"] / 2, p["width"] / 2 - WALL - 0.03), 4)

    def basin_x(self, p: dict) -> float:
        """The basin's centre in the base's frame: FRONT_STRIP behind the unit's front."""
        return round(p["depth"] / 2 - FRONT_STRIP - p["basin_half_depth"], 4)

    def hole(self, p: dict) -> Hole:
        return Hole(
            x=self.basin_x(p),
            half_x=p["basin_half_depth"] + HOLE_GAP,
            half_y=self.basin_half_width(p) + HOLE_GAP,
        )

    def build_base(self, name: str, p: dict, pose: Pose, rng: np.random.Generator) -> Body:
        w, d, h = p["width"], p["depth"], p["height"]
        front = d / 2 + PANEL / 2
        panel_h = h - 0.14
        shapes: list[Shape] = [
            Box(half_extents=(d / 2, w / 2, WALL / 2), pose=Pose(z=WALL / 2)),
            Box(half_extents=(d / 2, WALL / 2, h / 2), pose=Pose(y=w / 2 - WALL / 2, z=h / 2)),
            Box(half_extents=(d / 2, WALL / 2, h / 2), pose=Pose(y=-w / 2 + WALL / 2, z=h / 2)),
            Box(half_extents=(WALL / 2, w / 2, h / 2), pose=Pose(x=-d / 2 + WALL / 2, z=h / 2)),
            # the apron under the counter and two false doors: the sink base stores nothing
            Box(half_extents=(PANEL / 2, w / 2, 0.05), pose=Pose(x=front, z=h - 0.05)),
            *(
                Box(
                    half_extents=(PANEL / 2, w / 4 - 0.004, panel_h / 2),
                    pose=Pose(x=front, y=s * w / 4, z=0.02 + panel_h / 2),
                )
                for s in (-1, 1)
            ),
            *(
                Box(
                    half_extents=(0.008, 0.008, 0.05),
                    pose=Pose(x=d / 2 + PANEL + 0.02, y=s * 0.05, z=0.02 + 0.8 * panel_h),
                )
                for s in (-1, 1)
            ),
        ]
        return Body(
            name=name,
            category=Category.CABINET,
            asset=AssetRef(id=self.id, params={"label": self.label, "part": "base", **p}),
            pose=pose,
            shapes=shapes,
            rgba=jitter_rgba(rng, self.base_rgb, amount=0.04),
        )

    def build_basin(
        self, name: str, p: dict, pose: Pose, rng: np.random.Generator
    ) -> tuple[Body, Region]:
        """The basin, its origin at the bottom of the bowl (`pose` puts its rim at the
        counter top: p["bowl"] above the origin)."""
        hx, hy, bowl, t = p["basin_half_depth"], self.basin_half_width(p), p["bowl"], BASIN_WALL
        column = p["faucet_height"]
        faucet_x = -hx - FAUCET_SETBACK
        shapes: list[Shape] = [
            Box(half_extents=(hx, hy, t / 2), pose=Pose(z=t / 2)),
            *(
                Box(half_extents=(t / 2, hy, bowl / 2), pose=Pose(x=s * (hx - t / 2), z=bowl / 2))
                for s in (-1, 1)
            ),
            *(
                Box(
                    half_extents=(hx - t, t / 2, bowl / 2),
                    pose=Pose(y=s * (hy - t / 2), z=bowl / 2),
                )
                for s in (-1, 1)
            ),
            Cylinder(
                radius=FAUCET_RADIUS,
                length=column,
                pose=Pose(x=faucet_x, z=bowl + 0.001 + column / 2),
            ),
            Box(
                half_extents=(p["spout"] / 2, 0.012, 0.012),
                pose=Pose(x=faucet_x + p["spout"] / 2, z=bowl + column - 0.012),
            ),
        ]
        body = Body(
            name=name,
            category=Category.SINK,
            asset=AssetRef(id=self.id, params={"label": self.label, "part": "basin", **p}),
            pose=pose,
            shapes=shapes,
            rgba=jitter_rgba(rng, self.basin_rgb, amount=0.03),
        )
        inside = (bowl - t) / 2
        basin = Region(
            name=f"{name}::basin",
            kind=RegionKind.SPACE,
            body=name,
            box_pose=Pose(z=t + inside),
            half_extents=(hx - t, hy - t, inside),
        )
        return body, basin


STEEL, CERAMIC, COMPOSITE, COPPER = (
    (0.76, 0.77, 0.8),
    (0.96, 0.96, 0.95),
    (0.16, 0.16, 0.17),
    (0.72, 0.45, 0.2),
)

SINKS: dict[str, SinkAsset] = {
    a.id: a
    for a in [
        SinkAsset(
            "sink-01",
            "steel sink",
            (0.6, 0.8),
            0.75,
            (0.17, 0.2),
            (0.17, 0.21),
            STEEL,
            (0.93, 0.93, 0.9),
        ),
        SinkAsset(
            "sink-02",
            "ceramic sink",
            (0.6, 0.8),
            0.7,
            (0.18, 0.2),
            (0.18, 0.22),
            CERAMIC,
            (0.7, 0.55, 0.38),
        ),
        SinkAsset(
            "sink-03",
            "composite sink",
            (0.7, 0.9),
            0.7,
            (0.16, 0.19),
            (0.16, 0.2),
            COMPOSITE,
            (0.55, 0.56, 0.58),
        ),
        SinkAsset(
            "sink-04",
            "wide steel sink",
            (0.8, 0.9),
            0.8,
            (0.17, 0.2),
            (0.17, 0.2),
            STEEL,
            (0.22, 0.27, 0.42),
        ),
        SinkAsset(
            "sink-05",
            "bar sink",
            (0.55, 0.65),
            0.75,
            (0.16, 0.18),
            (0.15, 0.18),
            COPPER,
            (0.6, 0.7, 0.6),
        ),
    ]
}
