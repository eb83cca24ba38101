"""Rendering one scene from given cameras: RGB and a body/link segmentation mask.

Each render builds the scene in a World of its own (no shared physics client, so renders
can run in parallel threads) without the robot: it is not a planning object and must not
occlude or appear in what the model sees. PyBullet's TinyRenderer (CPU, headless) is
the reference renderer; the EGL plugin is tried when asked and used when it loads, and
every result says which renderer made it.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Literal

import numpy as np

from services.renderer.camera import CameraSpec
from services.renderer.segments import Segment, plan_segments
from shared.schemas.scene import Scene
from shared.world import bullet
from shared.world.bullet import pb
from shared.world.quiet import quiet_stdout
from shared.world.world import World

RendererChoice = Literal["auto", "tiny", "egl"]
TINY = "tiny"
EGL = "egl"

# Fixed lighting, so that pixels depend on the scene and camera only.
LIGHT_DIRECTION = (-0.4, 0.3, 1.0)
LIGHT_COLOR = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class RawView:
    """One camera's image: RGB (HxWx3 uint8) and segmentation mask (HxW int32, -1 empty)."""

    camera: CameraSpec
    rgb: np.ndarray
    mask: np.ndarray
    renderer: str


def _egl_plugin_path() -> str | None:
    spec = importlib.util.find_spec("eglRenderer")
    return spec.origin if spec is not None else None


def _load_egl(client) -> bool:
    """Load the EGL plugin into `client`; False (and nothing loaded) when it cannot."""
    path = _egl_plugin_path()
    if path is None:
        return False
    try:
        with quiet_stdout():
            return client.loadPlugin(path, "_eglRendererPlugin") >= 0
    except Exception:  # the plugin's failure modes are many (no libEGL, no device)
        return False


def capture(
    client, camera: CameraSpec, engine: int = pb.ER_TINY_RENDERER, flags: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """What `camera` sees in `client`'s world, as it is posed now: RGB (HxWx3 uint8) and
    the segmentation mask (HxW int32, -1 empty), under the fixed lighting."""
    with quiet_stdout():
        _, _, rgba, _, seg = client.getCameraImage(
            camera.width,
            camera.height,
            viewMatrix=camera.view_matrix(),
            projectionMatrix=camera.projection_matrix(),
            renderer=engine,
            flags=flags,
            lightDirection=LIGHT_DIRECTION,
            lightColor=LIGHT_COLOR,
            shadow=1,
        )
    shape = (camera.height, camera.width)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[..., :3].copy()
    mask = np.asarray(seg, dtype=np.int32).reshape(shape).copy()
    return rgb, mask


class RenderWorld:
    """A scene built for rendering: the robot left out, segments named, renderer chosen.

    `renderer`: "tiny" always uses TinyRenderer; "auto" tries the EGL plugin and falls back
    to TinyRenderer when it does not load; "egl" insists (RuntimeError otherwise).
    """

    def __init__(self, scene: Scene, renderer: RendererChoice = "tiny") -> None:
        self.scene = scene
        client = bullet.connect(False)
        # The EGL plugin draws only shapes created after it loads: load it before the bodies.
        egl_loaded = renderer != TINY and _load_egl(client)
        self.world = World(scene, with_robot=False, client=client)
        self.renderer = EGL if egl_loaded else TINY
        if renderer == EGL and self.renderer != EGL:
            self.close()
            raise RuntimeError("the EGL renderer plugin did not load")
        self.segments: list[Segment] = plan_segments(
            scene, self.world.body_ids, self.world.link_indices
        )

    def render(self, camera: CameraSpec) -> RawView:
        engine = pb.ER_BULLET_HARDWARE_OPENGL if self.renderer == EGL else pb.ER_TINY_RENDERER
        rgb, mask = capture(
            self.world.client, camera, engine, pb.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX
        )
        return RawView(camera, rgb, mask, self.renderer)

    def close(self) -> None:
        with quiet_stdout():  # the EGL plugin says goodbye on stdout
            self.world.close()

    def __enter__(self) -> RenderWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
