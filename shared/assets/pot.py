"""Pots and their lids. A pot is a fixed body standing on the cooktop: a floor disc and a
wall of flat segments round it, with side handles or one long handle; its inside is a
storage space. Its lid is a movable (an item of category lid: a disc with a knob, see
`items.py`) a little wider than the wall, made to sit on the rim.

Body frame: origin at the bottom centre. The space is the square round the inner circle
(what stands inside is within the circle: the wall is in the way of the rest), from the
floor to the rim, so a lid resting on the rim is not inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.assets.items import ItemAsset
from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Cylinder, Pose, Shape
from shared.schemas.scene import AssetRef, Body, Category, Region, RegionKind

FLOOR = 0.01
SEGMENTS = 16
LID_LIP = 0.008  # how far the lid reaches beyond the wall's outer corners


@dataclass(frozen=True)
class PotAsset:
    id: str
    label: str
    radius: Range  # inner
    depth: Range  # inner, floor to rim
    wall: Range
    handles: str  # side, long
    rgb: tuple[float, float, float]

    @property
    def lid_id(self) -> str:
        return "lid-" + self.id.split("-")[1]

    def sample_params(self, rng: np.random.Generator) -> dict:
        return {
            "radius": uniform(rng, self.radius),
            "depth": uniform(rng, self.depth),
            "wall": uniform(rng, self.wall),
            "handles": self.handles,
        }

    def rim_height(self, p: dict) -> float:
        return FLOOR + p["depth"]

    def outer_radius(self, p: dict) -> float:
        """Radius of the circle round the wall's outer corners."""
        r, t = p["radius"], p["wall"]
        return math.hypot(r + t, (r + t / 2) * math.tan(math.pi / SEGMENTS) + t / 2)

    def footprint_radius(self, p: dict) -> float:
        """Radius of the circle round the pot and its handles, seen from above."""
        reach = 0.04 if p["handles"] == "side" else 0.19
        return self.outer_radius(p) + reach

    def lid_params(self, p: dict, rng: np.random.Generator) -> dict:
        lid = LIDS[self.lid_id].sample_params(rng)
        return {**lid, "r": round(self.outer_radius(p) + LID_LIP, 4)}

    def build(
        self, name: str, params: dict, pose: Pose, rng: np.random.Generator
    ) -> tuple[Body, Region]:
        r, depth = params["radius"], params["depth"]
        body = Body(
            name=name,
            category=Category.POT,
            asset=AssetRef(id=self.id, params={"label": self.label, **params}),
            pose=pose,
            shapes=self.shapes(params),
            rgba=jitter_rgba(rng, self.rgb, amount=0.04),
        )
        inside = Region(
            name=f"{name}::inside",
            kind=RegionKind.SPACE,
            body=name,
            box_pose=Pose(z=FLOOR + depth / 2),
            half_extents=(r, r, depth / 2),
        )
        return body, inside

    def shapes(self, p: dict) -> list[Shape]:
        r, depth, t = p["radius"], p["depth"], p["wall"]
        centre = r + t / 2
        half_chord = centre * math.tan(math.pi / SEGMENTS) + t / 2  # overlapping corners
        outer = self.outer_radius(p)
        shapes: list[Shape] = [Cylinder(radius=r + t, length=FLOOR, pose=Pose(z=FLOOR / 2))]
        for k in range(SEGMENTS):
            angle = 2 * math.pi * k / SEGMENTS
            shapes.append(
                Box(
                    half_extents=(t / 2, half_chord, depth / 2),
                    pose=Pose(
                        x=round(centre * math.cos(angle), 6),
                        y=round(centre * math.sin(angle), 6),
                        z=FLOOR + depth / 2,
                        yaw=round(angle, 6),
                    ),
                )
            )
        top = FLOOR + depth
        if p["handles"] == "side":
            shapes += [
                Box(
                    half_extents=(0.02, 0.022, 0.007),
                    pose=Pose(y=s * (outer + 0.015), z=top - 0.025),
                )
                for s in (-1, 1)
            ]
        else:
            shapes.append(
                Box(half_extents=(0.013, 0.09, 0.008), pose=Pose(y=outer + 0.085, z=top - 0.02))
            )
        return shapes


POTS: dict[str, PotAsset] = {
    a.id: a
    for a in [
        PotAsset(
            "pot-01", "braiser", (0.12, 0.14), (0.06, 0.08), (0.006, 0.01), "side", (0.7, 0.15, 0.1)
        ),
        PotAsset(
            "pot-02",
            "stock pot",
            (0.1, 0.12),
            (0.15, 0.18),
            (0.005, 0.008),
            "side",
            (0.75, 0.76, 0.78),
        ),
        PotAsset(
            "pot-03",
            "dutch oven",
            (0.11, 0.13),
            (0.1, 0.12),
            (0.008, 0.012),
            "side",
            (0.15, 0.3, 0.6),
        ),
        PotAsset(
            "pot-04",
            "saucepan",
            (0.08, 0.1),
            (0.08, 0.1),
            (0.005, 0.008),
            "long",
            (0.75, 0.76, 0.78),
        ),
        PotAsset(
            "pot-05",
            "saute pan",
            (0.12, 0.14),
            (0.05, 0.065),
            (0.005, 0.008),
            "long",
            (0.15, 0.15, 0.16),
        ),
        PotAsset(
            "pot-06",
            "casserole",
            (0.1, 0.12),
            (0.08, 0.1),
            (0.006, 0.01),
            "side",
            (0.92, 0.88, 0.75),
        ),
    ]
}


def _lid(pot: PotAsset, rgb) -> ItemAsset:
    r = pot.radius[0] + 0.01, pot.radius[1] + 0.03  # set from the pot when built with it
    size = {"r": r, "t": (0.008, 0.012), "knob_r": (0.012, 0.017), "knob_h": (0.02, 0.03)}
    return ItemAsset(pot.lid_id, f"{pot.label} lid", "lid", size, rgb, Category.LID)


LIDS: dict[str, ItemAsset] = {
    lid.id: lid
    for lid in [
        _lid(POTS["pot-01"], (0.7, 0.15, 0.1)),
        _lid(POTS["pot-02"], (0.72, 0.73, 0.76)),
        _lid(POTS["pot-03"], (0.15, 0.3, 0.6)),
        _lid(POTS["pot-04"], (0.55, 0.6, 0.65)),
        _lid(POTS["pot-05"], (0.2, 0.2, 0.22)),
        _lid(POTS["pot-06"], (0.92, 0.88, 0.75)),
    ]
}
