"""Scorer service settings, from the environment (prefix `PIGI_SCORER_`)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import SettingsConfigDict

from services.api_guard import GuardSettings
from shared.schemas.limits import DEFAULT_MAX_OBJECTS, DEFAULT_MAX_SHAPES


class Settings(GuardSettings):
    """Also `api_token` (`PIGI_API_TOKEN`, sent to the renderer too) and `max_body_bytes`."""

    model_config = SettingsConfigDict(env_prefix="PIGI_SCORER_", protected_namespaces=())

    model_path: Path | None = None  # the checkpoint; /readyz fails until one is loaded
    renderer_url: str | None = None  # fetch crops from the renderer service, else in-process
    renderer_timeout: float = Field(30.0, gt=0)
    device: str = "auto"  # "auto": CUDA when available, else CPU
    # torch's CPU threads; None keeps torch's default, one per core. One where the scorer
    # shares its cores with planner workers (`pigi up` on a small machine).
    threads: int | None = Field(None, ge=1)
    max_plans: int = Field(1024, ge=1)
    # The renderer's limits, shared: objects are bodies, regions and doors.
    max_objects: int = Field(DEFAULT_MAX_OBJECTS, ge=1)
    max_shapes: int = Field(DEFAULT_MAX_SHAPES, ge=1)
    prepared_entries: int = Field(64, ge=0)  # problems whose images and encodings are kept
