"""Items: the movable objects (food, bottles, medicine, lids, staplers), all one kind of
asset: a form (how the primitives are laid out), size ranges and a colour. Body frame
origin is the bottom centre; every item stands upright.

The geometric queries (`height`, `width_across`, `footprint_radius`) are what placement
and grasp samplers ask of any movable, whatever its category.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Capsule, Cylinder, Pose, Shape, Sphere
from shared.schemas.scene import AssetRef, Body, Category

# The Panda's fingers open to 8 cm: every graspable item is at most this wide across its
# narrow side, and grasps close across a side no wider than this.
MAX_GRASP_WIDTH = 0.075

# Forms whose footprint is a rectangle of half extents (x, y) (boxes and box-bodied
# bottles), keyed to the parameter names of those half extents; every other form is round.
_BOXY = {"box": ("x", "y"), "square_bottle": ("x", "y"), "squeeze": ("x", "y")}
_BOXY["stapler"] = ("l", "w")


@dataclass(frozen=True)
class ItemAsset:
    id: str
    label: str
    # sphere, box, cylinder, capsule, bottle (food forms); flask, square_bottle, squeeze,
    # jar (bottles and medicine); stapler; lid
    form: str
    size: dict[str, Range]
    rgb: tuple[float, float, float]
    category: Category = Category.FOOD

    def sample_params(self, rng: np.random.Generator) -> dict[str, float]:
        return {key: uniform(rng, bounds) for key, bounds in self.size.items()}

    def build(self, name: str, params: dict, pose: Pose, rng: np.random.Generator) -> Body:
        return Body(
            name=name,
            category=self.category,
            asset=AssetRef(id=self.id, params={"label": self.label, **params}),
            pose=pose,
            movable=True,
            shapes=self.shapes(params),
            rgba=jitter_rgba(rng, self.rgb),
        )

    def shapes(self, p: dict) -> list[Shape]:
        match self.form:
            case "sphere":
                return [Sphere(radius=p["r"], pose=Pose(z=p["r"]))]
            case "box":
                return [Box(half_extents=(p["x"], p["y"], p["z"]), pose=Pose(z=p["z"]))]
            case "cylinder":
                return [Cylinder(radius=p["r"], length=p["h"], pose=Pose(z=p["h"] / 2))]
            case "capsule":
                half = p["h"] / 2 + p["r"]
                return [Capsule(radius=p["r"], length=p["h"], pose=Pose(z=half))]
            case "bottle":
                neck = 0.4 * p["r"]
                return [
                    Cylinder(radius=p["r"], length=p["h"], pose=Pose(z=p["h"] / 2)),
                    Cylinder(radius=neck, length=0.3 * p["h"], pose=Pose(z=1.15 * p["h"])),
                ]
            case "flask":  # body, shoulder, long neck: wine, beer, sauce bottles
                r, h = p["r"], p["h"]
                return [
                    Cylinder(radius=r, length=h, pose=Pose(z=h / 2)),
                    Cylinder(radius=0.75 * r, length=0.12 * h, pose=Pose(z=1.06 * h)),
                    Cylinder(radius=0.3 * r, length=0.4 * h, pose=Pose(z=1.32 * h)),
                ]
            case "square_bottle":  # a box body with a round neck
                x, y, z = p["x"], p["y"], p["z"]
                return [
                    Box(half_extents=(x, y, z), pose=Pose(z=z)),
                    Cylinder(radius=0.4 * min(x, y), length=0.6 * z, pose=Pose(z=2.3 * z)),
                ]
            case "squeeze":  # a flat box body with a wide cap on top
                x, y, z = p["x"], p["y"], p["z"]
                return [
                    Box(half_extents=(x, y, z), pose=Pose(z=z)),
                    Cylinder(radius=0.8 * min(x, y), length=0.3 * z, pose=Pose(z=2.15 * z)),
                ]
            case "jar":  # a pill jar: a cylinder with a slightly wider cap
                r, h = p["r"], p["h"]
                return [
                    Cylinder(radius=r, length=h, pose=Pose(z=h / 2)),
                    Cylinder(radius=1.05 * r, length=0.2 * h, pose=Pose(z=1.1 * h)),
                ]
            case "stapler":  # base plate, rear hinge block, arm over an open mouth
                ln, w, h = p["l"], p["w"], p["h"]
                return [
                    Box(half_extents=(ln, w, 0.1 * h), pose=Pose(z=0.1 * h)),
                    Box(
                        half_extents=(0.18 * ln, 0.9 * w, 0.3 * h),
                        pose=Pose(x=-0.82 * ln, z=0.5 * h),
                    ),
                    Box(
                        half_extents=(0.95 * ln, 0.8 * w, 0.225 * h),
                        pose=Pose(x=-0.05 * ln, z=0.775 * h),
                    ),
                ]
            case "lid":  # a disc with a knob
                r, t, kr, kh = p["r"], p["t"], p["knob_r"], p["knob_h"]
                return [
                    Cylinder(radius=r, length=t, pose=Pose(z=t / 2)),
                    Cylinder(radius=kr, length=kh, pose=Pose(z=t + kh / 2)),
                ]
        raise ValueError(f"unknown item form {self.form!r}")

    def height(self, p: dict) -> float:
        return {
            "sphere": lambda: 2 * p["r"],
            "box": lambda: 2 * p["z"],
            "cylinder": lambda: p["h"],
            "capsule": lambda: p["h"] + 2 * p["r"],
            "bottle": lambda: 1.3 * p["h"],
            "flask": lambda: 1.52 * p["h"],
            "square_bottle": lambda: 2.6 * p["z"],
            "squeeze": lambda: 2.3 * p["z"],
            "jar": lambda: 1.2 * p["h"],
            "stapler": lambda: p["h"],
            "lid": lambda: p["t"] + p["knob_h"],
        }[self.form]()

    def body_height(self, p: dict) -> float:
        """Height of the part a side grasp closes on: a bottle's or jar's body below its
        shoulder, neck or cap; the whole item otherwise."""
        return {
            "bottle": lambda: p["h"],
            "flask": lambda: p["h"],
            "square_bottle": lambda: 2 * p["z"],
            "squeeze": lambda: 2 * p["z"],
            "jar": lambda: p["h"],
        }.get(self.form, lambda: self.height(p))()

    def width_across(self, p: dict, angle: float) -> float:
        """Horizontal extent along a direction `angle` rad from the item's own x axis: what
        the fingers must span when they close along that direction."""
        return float(self.widths_across(p, np.asarray(angle)))

    def widths_across(self, p: dict, angles: np.ndarray) -> np.ndarray:
        """`width_across` at each of `angles` at once (the grasp sampler scans headings)."""
        if self.form in _BOXY:
            kx, ky = _BOXY[self.form]
            return 2 * (p[kx] * np.abs(np.cos(angles)) + p[ky] * np.abs(np.sin(angles)))
        return np.full(np.shape(angles), 2 * self.footprint_radius(p))

    def narrowest_across(self, p: dict, lo: float, hi: float) -> float:
        """The least `width_across` over directions from `lo` to `hi` rad: between multiples
        of a quarter turn the width is concave in the angle, so the least is at an end of
        the range or at a quarter turn inside it."""
        quarter = math.pi / 2
        turns = range(math.ceil(lo / quarter), math.floor(hi / quarter) + 1)
        return min(self.width_across(p, a) for a in (lo, hi, *(k * quarter for k in turns)))

    def footprint_radius(self, p: dict) -> float:
        """Radius of the circle that contains the item seen from above."""
        if self.form in _BOXY:
            kx, ky = _BOXY[self.form]
            return float(np.hypot(p[kx], p[ky]))
        if self.form == "jar":
            return 1.05 * p["r"]
        return p["r"]
