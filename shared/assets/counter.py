"""Counter tops: the slabs over the kitchen row, each a surface (where the slab has no
hole). One counter asset per kitchen gives every slab its material, thickness and how far
it overhangs the fronts; the slab over the sink has the basin's hole cut in it, and the
slab over an oven is its dark cooktop.

Body frame: origin at the bottom centre of the slab, the front edge facing +x; the top
face at z = thickness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Pose, Shape
from shared.schemas.scene import AssetRef, Body, Category, Region, RegionKind

COOKTOP_RGB = (0.08, 0.08, 0.09)


@dataclass(frozen=True)
class Hole:
    """A rectangular cut-out in a slab, in the slab's frame: centre and half extents."""

    x: float
    half_x: float
    half_y: float
    y: float = 0.0


@dataclass(frozen=True)
class CounterAsset:
    id: str
    label: str
    thickness: Range
    overhang: Range
    rgb: tuple[float, float, float]

    def sample_params(self, rng: np.random.Generator) -> dict:
        return {"thickness": uniform(rng, self.thickness), "overhang": uniform(rng, self.overhang)}

    def build(
        self,
        name: str,
        params: dict,
        pose: Pose,
        rng: np.random.Generator,
        hole: Hole | None = None,
        cooktop: bool = False,
    ) -> tuple[Body, Region | None]:
        """A slab of `params` (thickness, and the slab's `width` and `depth`); with a hole
        there is no surface (what is left round a basin is too narrow to put things on)."""
        t, w, d = params["thickness"], params["width"], params["depth"]
        extra = {"cooktop": True} if cooktop else {}
        if hole is not None:
            extra |= {
                "hole_x": hole.x,
                "hole_y": hole.y,
                "hole_half_x": hole.half_x,
                "hole_half_y": hole.half_y,
            }
        body = Body(
            name=name,
            category=Category.COUNTER,
            asset=AssetRef(id=self.id, params={"label": self.label, **params, **extra}),
            pose=pose,
            shapes=_slab(w, d, t) if hole is None else _slab_with_hole(w, d, t, hole),
            rgba=jitter_rgba(rng, COOKTOP_RGB if cooktop else self.rgb, amount=0.03),
        )
        if hole is not None:
            return body, None
        top = Region(
            name=name,
            kind=RegionKind.SURFACE,
            body=name,
            box_pose=Pose(z=t),
            half_extents=(d / 2, w / 2, 0.0),
        )
        return body, top


def _slab(w: float, d: float, t: float) -> list[Shape]:
    return [Box(half_extents=(d / 2, w / 2, t / 2), pose=Pose(z=t / 2))]


def _slab_with_hole(w: float, d: float, t: float, hole: Hole) -> list[Shape]:
    """Four boxes round the hole: full-width strips behind and in front of it, and one
    either side of it."""
    back, front = hole.x - hole.half_x, hole.x + hole.half_x
    left, right = hole.y - hole.half_y, hole.y + hole.half_y
    return [
        Box(
            half_extents=((back + d / 2) / 2, w / 2, t / 2),
            pose=Pose(x=(back - d / 2) / 2, z=t / 2),
        ),
        Box(
            half_extents=((d / 2 - front) / 2, w / 2, t / 2),
            pose=Pose(x=(front + d / 2) / 2, z=t / 2),
        ),
        Box(
            half_extents=(hole.half_x, (left + w / 2) / 2, t / 2),
            pose=Pose(x=hole.x, y=(left - w / 2) / 2, z=t / 2),
        ),
        Box(
            half_extents=(hole.half_x, (w / 2 - right) / 2, t / 2),
            pose=Pose(x=hole.x, y=(right + w / 2) / 2, z=t / 2),
        ),
    ]


COUNTERS: dict[str, CounterAsset] = {
    a.id: a
    for a in [
        CounterAsset(
            "counter-01", "granite counter", (0.03, 0.04), (0.02, 0.04), (0.45, 0.45, 0.47)
        ),
        CounterAsset("counter-02", "butcher block", (0.04, 0.05), (0.02, 0.03), (0.72, 0.52, 0.32)),
        CounterAsset("counter-03", "white quartz", (0.03, 0.04), (0.02, 0.04), (0.93, 0.93, 0.9)),
        CounterAsset("counter-04", "black stone", (0.03, 0.04), (0.025, 0.04), (0.18, 0.18, 0.2)),
        CounterAsset(
            "counter-05", "concrete counter", (0.04, 0.05), (0.02, 0.035), (0.62, 0.62, 0.6)
        ),
    ]
}
