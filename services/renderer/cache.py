"""Caching rendered views by (scene, camera, renderer choice).

Rendering is deterministic, so a view is a pure function of the scene JSON, the camera JSON
and which renderer was asked for; the key is a sha256 of those. Views live in an in-memory
LRU (per Renderer, thread-safe) and, when a directory is given, as one npz per key on disk
so they survive restarts and can be shared between workers.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from services.renderer.camera import CameraSpec
from services.renderer.engine import RawView
from shared.schemas.scene import Scene


def scene_hash(scene: Scene) -> str:
    return hashlib.sha256(scene.model_dump_json().encode()).hexdigest()


def view_key(scene_digest: str, camera: CameraSpec, renderer: str) -> str:
    text = f"{scene_digest}\n{camera.model_dump_json()}\n{renderer}"
    return hashlib.sha256(text.encode()).hexdigest()


class ViewCache:
    """An LRU of RawViews with an optional npz directory behind it."""

    def __init__(self, max_entries: int = 128, directory: str | Path | None = None) -> None:
        self.max_entries = max_entries
        self.directory = Path(directory) if directory is not None else None
        if self.directory is not None:
            self.directory.mkdir(parents=True, exist_ok=True)
        self._memory: OrderedDict[str, RawView] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: str, camera: CameraSpec) -> RawView | None:
        with self._lock:
            view = self._memory.get(key)
            if view is not None:
                self._memory.move_to_end(key)
                self.hits += 1
                return view
        view = self._read(key, camera)
        with self._lock:
            if view is None:
                self.misses += 1
                return None
            self.hits += 1
            self._remember(key, view)
        return view

    def put(self, key: str, view: RawView) -> None:
        with self._lock:
            self._remember(key, view)
        self._write(key, view)

    def _remember(self, key: str, view: RawView) -> None:
        if self.max_entries <= 0:
            return
        self._memory[key] = view
        self._memory.move_to_end(key)
        while len(self._memory) > self.max_entries:
            self._memory.popitem(last=False)

    def _path(self, key: str) -> Path | None:
        return None if self.directory is None else self.directory / f"{key}.npz"

    def _read(self, key: str, camera: CameraSpec) -> RawView | None:
        path = self._path(key)
        if path is None or not path.exists():
            return None
        try:
            with np.load(path) as data:
                return RawView(camera, data["rgb"], data["mask"], str(data["renderer"]))
        except (OSError, KeyError, ValueError):  # a torn or foreign file: render again
            return None

    def _write(self, key: str, view: RawView) -> None:
        path = self._path(key)
        if path is None:
            return
        # Write then rename, so a concurrent reader never sees half a file.
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, rgb=view.rgb, mask=view.mask, renderer=view.renderer)
        os.replace(tmp, path)

    def __len__(self) -> int:
        return len(self._memory)
