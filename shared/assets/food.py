"""Food items: the movables of the Fridges, and the Kitchens' food. Body frame origin is
the bottom centre (see `items.py`, the one asset kind of every movable)."""

from __future__ import annotations

from shared.assets.items import MAX_GRASP_WIDTH, ItemAsset

FoodAsset = ItemAsset  # a food is an item of category food, the default

__all__ = ["FOODS", "MAX_GRASP_WIDTH", "FoodAsset"]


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
