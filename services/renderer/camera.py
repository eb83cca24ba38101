"""Camera specs as plain data, so a camera can be hashed, cached, sent and compared.

A camera is a pinhole looking from `position` at `target`; `fov` is the vertical field of
view in degrees (PyBullet's convention). The matrices are computed with PyBullet's own
helpers so the image matches what `getCameraImage` renders.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, model_validator

from shared.schemas.geometry import Frozen, Position
from shared.schemas.limits import MAX_COORDINATE, MAX_NAME
from shared.world.bullet import pb

Pixels = Annotated[int, Field(ge=8, le=4096)]


class CameraSpec(Frozen):
    """Where a camera is, what it looks at, and the image it makes."""

    name: str = Field("camera", max_length=MAX_NAME)
    position: Position
    target: Position
    up: Position = (0.0, 0.0, 1.0)
    fov: Annotated[float, Field(gt=1.0, lt=170.0)] = 60.0
    width: Pixels = 320
    height: Pixels = 240
    near: Annotated[float, Field(gt=0.0, le=MAX_COORDINATE)] = 0.05
    far: Annotated[float, Field(gt=0.0, le=MAX_COORDINATE)] = 10.0

    @model_validator(mode="after")
    def _check(self) -> CameraSpec:
        if self.far <= self.near:
            raise ValueError(f"far ({self.far}) must be beyond near ({self.near})")
        if math.dist(self.position, self.target) < 1e-6:
            raise ValueError("position and target must differ")
        if max(abs(v) for v in self.up) < 1e-6:
            raise ValueError("up must not be zero")
        return self

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def view_matrix(self) -> tuple[float, ...]:
        return pb.computeViewMatrix(self.position, self.target, self.up)

    def projection_matrix(self) -> tuple[float, ...]:
        return pb.computeProjectionMatrixFOV(self.fov, self.aspect, self.near, self.far)

    def resized(self, width: int, height: int) -> CameraSpec:
        """The same viewpoint at another resolution (benchmarks, thumbnails)."""
        return self.model_copy(update={"width": width, "height": height})
