"""What the model sees of one object: the view with everything else painted background,
and a fixed-size crop centred on the object.

The crop is a square around the object's pixel bounding box, grown by `padding` (a
fraction of the box's longer side) and filled with background where it leaves the image,
so the object stays centred even at the image edge. An object no pixel of which is seen
gives background-only images: "hidden" is information too, not an error.

Only the crop's window is segmented (the same pixels as segmenting the whole view first);
the full segmented view is made when asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from PIL import Image

BACKGROUND = (178, 178, 204)
DEFAULT_CROP = 64
DEFAULT_PADDING = 0.15


@dataclass(frozen=True)
class ObjectView:
    """One object in one camera: its segmented full view, its crop, and where it is."""

    name: str
    crop: np.ndarray  # SxSx3 uint8
    bbox: tuple[int, int, int, int] | None  # (row0, col0, row1, col1), exclusive; None hidden
    pixels: int
    rgb: np.ndarray = field(repr=False)  # the camera's view (shared, not copied)
    where: np.ndarray = field(repr=False)  # HxW bool: the object's pixels

    @property
    def visible(self) -> bool:
        return self.pixels > 0

    @property
    def segmented(self) -> np.ndarray:
        """HxWx3 uint8: the view with every other pixel background."""
        return segment_image(self.rgb, self.where)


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


def _window(bbox: tuple[int, int, int, int], padding: float) -> tuple[int, int, int]:
    """(top, left, side) of the square around `bbox`, grown by `padding`."""
    r0, c0, r1, c1 = bbox
    side = max(r1 - r0, c1 - c0)
    side = max(int(np.ceil(side * (1 + 2 * padding))), 4)
    return (r0 + r1 - side) // 2, (c0 + c1 - side) // 2, side


def crop_square(
    image: np.ndarray,
    bbox: tuple[int, int, int, int],
    size: int,
    padding: float,
    pixels: np.ndarray | None = None,
) -> np.ndarray:
    """A size x size crop of `image` centred on `bbox`, padded with background; with
    `pixels`, only those pixels of `image` are kept."""
    top, left, side = _window(bbox, padding)
    canvas = np.empty((side, side, 3), dtype=np.uint8)
    canvas[...] = BACKGROUND
    h, w = image.shape[:2]
    src_r0, src_c0 = max(top, 0), max(left, 0)
    src_r1, src_c1 = min(top + side, h), min(left + side, w)
    into = canvas[src_r0 - top : src_r1 - top, src_c0 - left : src_c1 - left]
    window = image[src_r0:src_r1, src_c0:src_c1]
    if pixels is None:
        into[...] = window
    else:
        keep = pixels[src_r0:src_r1, src_c0:src_c1]
        into[keep] = window[keep]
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
    crop = (
        background((size, size, 3)) if box is None else crop_square(rgb, box, size, padding, pixels)
    )
    return ObjectView(name, crop, box, int(pixels.sum()), rgb, pixels)
