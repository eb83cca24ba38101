"""Kitchen cabinets: carcasses (see `carcass.py`) of category cabinet, in three families.

- base cabinets stand in the row under the counter, one or two doors (vertical hinges),
  the handle near the top of the door;
- wall cabinets hang above the counter, the handle near the bottom;
- tall cabinets stand at an end of the row, floor to above head height.

A kitchen row fixes depth and height for the units standing in it (and a wall cabinet's
width to the unit below it); the ranges here are what the variant is drawn from alone.
"""

from __future__ import annotations

from shared.assets.carcass import CarcassAsset
from shared.schemas.scene import Category

CABINET_DOOR_UPPER = (1.5, 2.0)  # hinges open to 86-115 degrees
WHITE, OAK, SAGE, NAVY, GREY, WALNUT = (
    (0.93, 0.93, 0.9),
    (0.7, 0.55, 0.38),
    (0.6, 0.7, 0.6),
    (0.22, 0.27, 0.42),
    (0.55, 0.56, 0.58),
    (0.45, 0.3, 0.2),
)
BASE_DEPTH, BASE_HEIGHT = (0.56, 0.62), (0.8, 0.88)
WALL_DEPTH = (0.3, 0.36)
TALL_HEIGHT = (1.9, 2.1)


def _cab(
    prefix: str, i: int, label: str, layout: str, shelves: int, width, depth, height, rgb, grip
):
    return CarcassAsset(
        f"{prefix}-{i:02d}",
        label,
        layout,
        shelves,
        width,
        depth,
        height,
        rgb,
        door_upper=CABINET_DOOR_UPPER,
        category=Category.CABINET,
        grip_at=grip,
    )


def _base(i, label, layout, shelves, width, rgb) -> CarcassAsset:
    return _cab("cabinet", i, label, layout, shelves, width, BASE_DEPTH, BASE_HEIGHT, rgb, 0.85)


def _wall(i, label, layout, shelves, width, height, rgb) -> CarcassAsset:
    return _cab("wallcabinet", i, label, layout, shelves, width, WALL_DEPTH, height, rgb, 0.15)


def _tall(i, label, layout, shelves, width, rgb) -> CarcassAsset:
    return _cab("tallcabinet", i, label, layout, shelves, width, BASE_DEPTH, TALL_HEIGHT, rgb, 0.5)


BASE_CABINETS: dict[str, CarcassAsset] = {
    a.id: a
    for a in [
        _base(1, "base cabinet", "single", 1, (0.4, 0.5), WHITE),
        _base(2, "narrow base cabinet", "single", 0, (0.32, 0.4), OAK),
        _base(3, "double base cabinet", "french", 1, (0.6, 0.8), SAGE),
        _base(4, "wide double base cabinet", "french", 0, (0.8, 0.9), NAVY),
        _base(5, "pantry base cabinet", "single", 2, (0.45, 0.6), GREY),
        _base(6, "two-tier base cabinet", "stacked", 1, (0.45, 0.6), WALNUT),
    ]
}

# A wall cabinet takes the width of the unit below it: single doors up to 0.6 m, then two.
WALL_CABINETS: dict[str, CarcassAsset] = {
    a.id: a
    for a in [
        _wall(1, "wall cabinet", "single", 1, (0.3, 0.6), (0.55, 0.7), WHITE),
        _wall(2, "double wall cabinet", "french", 1, (0.55, 0.95), (0.55, 0.7), OAK),
        _wall(3, "short wall cabinet", "single", 0, (0.3, 0.6), (0.35, 0.45), SAGE),
        _wall(4, "short double wall cabinet", "french", 0, (0.55, 0.95), (0.35, 0.45), GREY),
        _wall(5, "tall wall cabinet", "single", 2, (0.3, 0.6), (0.7, 0.8), NAVY),
        _wall(6, "tall double wall cabinet", "french", 2, (0.55, 0.95), (0.7, 0.8), WALNUT),
    ]
}

TALL_CABINETS: dict[str, CarcassAsset] = {
    a.id: a
    for a in [
        _tall(1, "pantry", "stacked", 3, (0.45, 0.6), WHITE),
        _tall(2, "broom cupboard", "single", 2, (0.4, 0.5), OAK),
        _tall(3, "double pantry", "french", 4, (0.6, 0.8), SAGE),
        _tall(4, "tall cabinet", "stacked", 2, (0.5, 0.6), GREY),
        _tall(5, "larder", "triple", 3, (0.6, 0.75), NAVY),
    ]
}
