"""Fridges: carcasses (see `carcass.py`) of category fridge, with the handle of a
full-height door in its middle and doors that open up to 1.7-2.3 rad. Seven variants
stand on the Fridges' tables; the Kitchens put them under a counter as mini fridges.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared.assets.carcass import (
    DOOR_THICKNESS,
    HANDLE_STANDOFF,
    LAYOUTS,
    SHELF,
    WALL,
    CarcassAsset,
)
from shared.schemas.scene import Category

__all__ = [
    "DOOR_THICKNESS",
    "FRIDGES",
    "HANDLE_STANDOFF",
    "LAYOUTS",
    "SHELF",
    "WALL",
    "FridgeAsset",
]


@dataclass(frozen=True)
class FridgeAsset(CarcassAsset):
    category: Category = Category.FRIDGE


def _f(i: int, label: str, layout: str, shelves: int, width, depth, height, rgb) -> FridgeAsset:
    return FridgeAsset(f"fridge-{i:02d}", label, layout, shelves, width, depth, height, rgb)


FRIDGES: dict[str, FridgeAsset] = {
    a.id: a
    for a in [
        _f(
            1,
            "cube fridge",
            "single",
            0,
            (0.36, 0.46),
            (0.36, 0.44),
            (0.36, 0.46),
            (0.92, 0.92, 0.95),
        ),
        _f(
            2,
            "compact fridge",
            "single",
            1,
            (0.4, 0.5),
            (0.38, 0.46),
            (0.45, 0.58),
            (0.75, 0.78, 0.8),
        ),
        _f(
            3,
            "french mini fridge",
            "french",
            0,
            (0.46, 0.6),
            (0.38, 0.46),
            (0.38, 0.5),
            (0.85, 0.2, 0.2),
        ),
        _f(
            4,
            "french fridge",
            "french",
            1,
            (0.5, 0.62),
            (0.4, 0.48),
            (0.46, 0.6),
            (0.2, 0.22, 0.25),
        ),
        _f(
            5,
            "two-door fridge",
            "stacked",
            1,
            (0.4, 0.52),
            (0.38, 0.46),
            (0.5, 0.62),
            (0.9, 0.88, 0.8),
        ),
        _f(
            6,
            "three-door fridge",
            "triple",
            1,
            (0.5, 0.62),
            (0.4, 0.48),
            (0.52, 0.64),
            (0.55, 0.75, 0.9),
        ),
        _f(
            7,
            "retro fridge",
            "single",
            2,
            (0.42, 0.52),
            (0.38, 0.46),
            (0.5, 0.64),
            (0.55, 0.85, 0.75),
        ),
    ]
}
