"""Bottles: tall movables of category bottle, each narrow enough for the Panda's fingers
(see `items.py` for the forms)."""

from __future__ import annotations

from shared.assets.items import ItemAsset
from shared.schemas.scene import Category


def _b(i: int, label: str, form: str, size: dict, rgb) -> ItemAsset:
    return ItemAsset(f"bottle-{i:02d}", label, form, size, rgb, Category.BOTTLE)


BOTTLES: dict[str, ItemAsset] = {
    a.id: a
    for a in [
        _b(1, "wine bottle", "flask", {"r": (0.034, 0.0365), "h": (0.15, 0.19)}, (0.15, 0.35, 0.2)),
        _b(2, "water bottle", "bottle", {"r": (0.03, 0.035), "h": (0.15, 0.19)}, (0.6, 0.8, 0.95)),
        _b(
            3,
            "soy sauce bottle",
            "flask",
            {"r": (0.024, 0.03), "h": (0.09, 0.12)},
            (0.2, 0.1, 0.05),
        ),
        _b(
            4,
            "olive oil bottle",
            "square_bottle",
            {"x": (0.022, 0.028), "y": (0.022, 0.028), "z": (0.07, 0.09)},
            (0.55, 0.6, 0.15),
        ),
        _b(
            5,
            "ketchup bottle",
            "squeeze",
            {"x": (0.03, 0.036), "y": (0.02, 0.025), "z": (0.06, 0.075)},
            (0.8, 0.1, 0.08),
        ),
        _b(6, "beer bottle", "flask", {"r": (0.028, 0.032), "h": (0.11, 0.14)}, (0.45, 0.25, 0.08)),
    ]
}
