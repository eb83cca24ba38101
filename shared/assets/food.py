"""Food items: the movable objects. Body frame origin is the bottom centre."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.assets.sampling import Range, jitter_rgba, uniform
from shared.schemas.geometry import Box, Capsule, Cylinder, Pose, Shape, Sphere
from shared.schemas.scene import AssetRef, Body, Category

# The Panda's fingers open to 8 cm: every food item is at most this wide across its
# narrow side, and grasps close across a side no wider than this.
MAX_GRASP_WIDTH = 0.075


@dataclass(frozen=True)
class FoodAsset:
    id: str
    label: str
    form: str  # sphere, box, cylinder, capsule, bottle
    size: dict[str, Range]
    rgb: tuple[float, float, float]

    def sample_params(self, rng: np.random.Generator) -> dict[str, float]:
        return {key: uniform(rng, bounds) for key, bounds in self.size.items()}

    def build(self, name: str, params: dict, pose: Pose, rng: np.random.Generator) -> Body:
        return Body(
            name=name,
            category=Category.FOOD,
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
        raise ValueError(f"unknown food form {self.form!r}")

    def height(self, p: dict) -> float:
        return {
            "sphere": lambda: 2 * p["r"],
            "box": lambda: 2 * p["z"],
            "cylinder": lambda: p["h"],
            "capsule": lambda: p["h"] + 2 * p["r"],
            "bottle": lambda: 1.3 * p["h"],
        }[self.form]()

    def width_across(self, p: dict, angle: float) -> float:
        """Horizontal extent along a direction `angle` rad from the item's own x axis: what
        the fingers must span when they close along that direction."""
        if self.form == "box":
            return float(2 * (p["x"] * abs(np.cos(angle)) + p["y"] * abs(np.sin(angle))))
        return 2 * p["r"]

    def footprint_radius(self, p: dict) -> float:
        """Radius of the circle that contains the item seen from above."""
        if self.form == "box":
            return float(np.hypot(p["x"], p["y"]))
        return p["r"]


FOODS: dict[str, FoodAsset] = {
    a.id: a
    for a in [
        FoodAsset("food-01", "tomato", "sphere", {"r": (0.028, 0.036)}, (0.85, 0.12, 0.1)),
        FoodAsset("food-02", "apple", "sphere", {"r": (0.032, 0.037)}, (0.45, 0.75, 0.2)),
        FoodAsset("food-03", "orange", "sphere", {"r": (0.03, 0.036)}, (0.98, 0.55, 0.1)),
        FoodAsset(
            "food-04",
            "milk carton",
            "box",
            {"x": (0.025, 0.032), "y": (0.025, 0.032), "z": (0.05, 0.07)},
            (0.95, 0.95, 0.92),
        ),
        FoodAsset(
            "food-05",
            "cheese",
            "box",
            {"x": (0.03, 0.045), "y": (0.02, 0.03), "z": (0.015, 0.025)},
            (0.98, 0.85, 0.25),
        ),
        FoodAsset(
            "food-06",
            "soda can",
            "cylinder",
            {"r": (0.03, 0.034), "h": (0.1, 0.12)},
            (0.2, 0.35, 0.85),
        ),
        FoodAsset(
            "food-07",
            "yogurt",
            "cylinder",
            {"r": (0.03, 0.036), "h": (0.05, 0.07)},
            (0.95, 0.7, 0.8),
        ),
        FoodAsset(
            "food-08",
            "pepper",
            "capsule",
            {"r": (0.026, 0.032), "h": (0.02, 0.05)},
            (0.3, 0.65, 0.15),
        ),
        FoodAsset(
            "food-09",
            "juice bottle",
            "bottle",
            {"r": (0.028, 0.034), "h": (0.09, 0.12)},
            (0.95, 0.6, 0.05),
        ),
    ]
}
