"""Renderer service settings, from the environment (prefix `PIGI_RENDERER_`)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import SettingsConfigDict

from services.api_guard import GuardSettings
from shared.schemas.limits import DEFAULT_MAX_OBJECTS, DEFAULT_MAX_SHAPES


class Settings(GuardSettings):
    """Everything the service is configured by; limits refuse requests with a 422 (also
    `api_token`, from `PIGI_API_TOKEN`, and `max_body_bytes`: a larger body is a 413)."""

    model_config = SettingsConfigDict(env_prefix="PIGI_RENDERER_")

    # "tiny" by default: deterministic and, on CPU-only hosts, faster per scene than EGL,
    # whose plugin costs ~0.7 s to load per render world (see bench/results/render.json).
    renderer: Literal["auto", "tiny", "egl"] = "tiny"
    crop_size: int = Field(64, ge=8)
    padding: float = Field(0.15, ge=0.0, le=2.0)
    cache_entries: int = Field(128, ge=0)
    cache_dir: Path | None = None
    max_width: int = Field(1280, ge=8)
    max_height: int = Field(1024, ge=8)
    max_cameras: int = Field(8, ge=1)
    # The scorer's limits, shared: objects are bodies, regions and doors.
    max_objects: int = Field(DEFAULT_MAX_OBJECTS, ge=1)
    max_shapes: int = Field(DEFAULT_MAX_SHAPES, ge=1)
    max_crop_size: int = Field(256, ge=8)
    # POST /v1/replay: frames (fps x seconds), frame size, and the solution's waypoints
    # (each is collision-checked as the validator replays it).
    max_replay_frames: int = Field(300, ge=1)
    max_replay_width: int = Field(800, ge=8)
    max_replay_height: int = Field(600, ge=8)
    max_replay_waypoints: int = Field(20000, ge=1)
