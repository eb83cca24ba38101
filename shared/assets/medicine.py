"""Medicine: small boxes (and a pill jar) of category medicine."""

from __future__ import annotations

from shared.assets.items import ItemAsset
from shared.schemas.scene import Category


def _m(i: int, label: str, form: str, size: dict, rgb) -> ItemAsset:
    return ItemAsset(f"medicine-{i:02d}", label, form, size, rgb, Category.MEDICINE)


def _box(x, y, z) -> dict:
    return {"x": x, "y": y, "z": z}


MEDICINES: dict[str, ItemAsset] = {
    a.id: a
    for a in [
        _m(
            1,
            "pill box",
            "box",
            _box((0.03, 0.045), (0.015, 0.025), (0.02, 0.03)),
            (0.9, 0.92, 1.0),
        ),
        _m(
            2,
            "blister pack box",
            "box",
            _box((0.04, 0.055), (0.012, 0.02), (0.015, 0.022)),
            (0.3, 0.55, 0.9),
        ),
        _m(
            3,
            "syrup box",
            "box",
            _box((0.025, 0.032), (0.025, 0.032), (0.05, 0.065)),
            (0.95, 0.55, 0.2),
        ),
        _m(
            4,
            "ointment box",
            "box",
            _box((0.06, 0.075), (0.015, 0.02), (0.015, 0.02)),
            (0.85, 0.85, 0.3),
        ),
        _m(
            5,
            "vitamin box",
            "box",
            _box((0.035, 0.045), (0.03, 0.036), (0.035, 0.05)),
            (0.35, 0.75, 0.4),
        ),
        _m(6, "pill jar", "jar", {"r": (0.02, 0.028), "h": (0.05, 0.08)}, (0.95, 0.6, 0.1)),
    ]
}
