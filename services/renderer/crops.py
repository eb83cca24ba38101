"""What the model sees of one object: the view with everything else painted background,
and a fixed-size crop centred on the object.

The crop is a square around the object's pixel bounding box, grown by `padding` (a
fraction of the box's longer side) and filled with background where it leaves the image,
so the object stays centred even at the image edge. An object no pixel of which is seen
gives background-only images: "hidden" is information too, not an error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image

BACKGROUND = (178, 178, 204)
DEFAULT_CROP = 64
DEFAULT_PADDING = 0.15


@dataclass(frozen=True)
class ObjectView:
    """One object in one camera: its segmented full view, its crop, and where it is."""

    name: str
    segmented: np.ndarray  # HxWx3 uint8
    crop: np.ndarray  # SxSx3 uint8
    bbox: tuple[int, int, int, int] | None  # (row0, col0, row1, col1), exclusive; None hidden
    pixels: int

    @property
    def visible(self) -> bool:
        return self.pixels > 0


def segment_image(rgb: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """`rgb` where `pixels` is True, the background colour elsewhere."""
    out = np.empty_like(rgb)
    out[...] = BACKGROUND
    out[pixels] = rgb[pixels]
    return out


def bounding_box(pixels: np.ndarray) -> tuple[int, int, int, int] | None:
    rows, cols = np.flatnonzero(pixels.any(1)), np.flatnonzero(pixels.any(0))
    if rows.size == 0:
        return None
    return int(rows[0]), int(cols[0]), int(rows[-1]) + 1, int(cols[-1]) + 1


def crop_square(
    image: np.ndarray, bbox: tuple[int, int, int, int], size: int, padding: float
) -> np.ndarray:
    """A size x size crop of `image` centred on `bbox`, padded with background."""
    r0, c0, r1, c1 = bbox
    side = max(r1 - r0, c1 - c0)
    side = max(int(np.ceil(side * (1 + 2 * padding))), 4)
    top = (r0 + r1 - side) // 2
    left = (c0 + c1 - side) // 2
    canvas = np.empty((side, side, 3), dtype=np.uint8)
    canvas[...] = BACKGROUND
    h, w = image.shape[:2]
    src_r0, src_c0 = max(top, 0), max(left, 0)
    src_r1, src_c1 = min(top + side, h), min(left + side, w)
    canvas[src_r0 - top : src_r1 - top, src_c0 - left : src_c1 - left] = image[
        src_r0:src_r1, src_c0:src_c1
    ]
    resized = Image.fromarray(canvas).resize((size, size), Image.Resampling.BILINEAR)
    return np.asarray(resized, dtype=np.uint8)


def background(shape: tuple[int, ...]) -> np.ndarray:
    out = np.empty(shape, dtype=np.uint8)
    out[...] = BACKGROUND
    return out


def object_view(
    name: str,
    rgb: np.ndarray,
    pixels: np.ndarray,
    size: int = DEFAULT_CROP,
    padding: float = DEFAULT_PADDING,
) -> ObjectView:
    box = bounding_box(pixels)
    segmented = segment_image(rgb, pixels)
    crop = (
        background((size, size, 3)) if box is None else crop_square(segmented, box, size, padding)
    )
    return ObjectView(name, segmented, crop, box, int(pixels.sum()))
