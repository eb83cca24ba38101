"""Renderer: segmented per-object camera images of a scene, as a library and a service.

from services.renderer import Renderer
result = Renderer().render(scene, "fridges")
result.crops("tomato1")  # one 64x64x3 uint8 crop per camera
"""

from services.renderer.camera import CameraSpec
from services.renderer.crops import BACKGROUND, ObjectView
from services.renderer.pipeline import CameraView, Renderer, RenderResult
from services.renderer.presets import PRESETS, cameras_for, preset_for_problem_set
from services.renderer.segments import ObjectKind, Segment

__all__ = [
    "BACKGROUND",
    "PRESETS",
    "CameraSpec",
    "CameraView",
    "ObjectKind",
    "ObjectView",
    "RenderResult",
    "Renderer",
    "Segment",
    "cameras_for",
    "preset_for_problem_set",
]
