"""Staplers: the unseen category. No training set has one; `fridge-to-fridge-stapler`
makes one the goal item, for the paper's zero-shot test."""

from __future__ import annotations

from shared.assets.items import ItemAsset
from shared.schemas.scene import Category


def _s(i: int, label: str, length, width, height, rgb) -> ItemAsset:
    size = {"l": length, "w": width, "h": height}  # half length, half width, height
    return ItemAsset(f"stapler-{i:02d}", label, "stapler", size, rgb, Category.STAPLER)


STAPLERS: dict[str, ItemAsset] = {
    a.id: a
    for a in [
        _s(1, "desk stapler", (0.065, 0.08), (0.018, 0.022), (0.05, 0.06), (0.12, 0.12, 0.13)),
        _s(2, "mini stapler", (0.04, 0.05), (0.013, 0.016), (0.035, 0.045), (0.85, 0.15, 0.15)),
        _s(3, "heavy-duty stapler", (0.09, 0.1), (0.025, 0.03), (0.07, 0.085), (0.5, 0.52, 0.55)),
        _s(4, "long-reach stapler", (0.1, 0.12), (0.02, 0.024), (0.05, 0.06), (0.2, 0.3, 0.75)),
        _s(5, "plastic stapler", (0.06, 0.075), (0.02, 0.025), (0.045, 0.055), (0.3, 0.7, 0.35)),
        _s(6, "office stapler", (0.07, 0.085), (0.02, 0.024), (0.055, 0.065), (0.78, 0.8, 0.82)),
    ]
}
