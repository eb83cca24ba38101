"""Small helpers for sampling asset parameters reproducibly."""

from __future__ import annotations

import numpy as np

Range = tuple[float, float]


def uniform(rng: np.random.Generator, bounds: Range, digits: int = 4) -> float:
    """A uniform sample, rounded so that scenes serialise to short, stable JSON."""
    return round(float(rng.uniform(*bounds)), digits)


def jitter_rgba(
    rng: np.random.Generator, rgb: tuple[float, float, float], amount: float = 0.06
) -> tuple[float, float, float, float]:
    noisy = np.clip(np.asarray(rgb) + rng.uniform(-amount, amount, size=3), 0.0, 1.0)
    return (*(round(float(v), 3) for v in noisy), 1.0)
