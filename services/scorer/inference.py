"""Scoring plans with a trained model: images encoded once per problem, plans in one batch.

`Scorer(model)` implements the planner's scorer protocol (`name`, `score`). Crops come
from an image source: the renderer library in-process (`LocalImages`) or the renderer
service over HTTP (`HttpImages`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from services.scorer.batch import Item, collate
from services.scorer.features import ProblemFeatures, Vocabulary, featurize, plan_tokens
from services.scorer.model import PigiNet
from services.scorer.train import pick_device
from shared.schemas import Problem, TaskPlan

Crops = dict[str, list[np.ndarray]]


class LocalImages:
    """Renders in-process with the renderer library (its view cache is kept)."""

    def __init__(self, crop_size: int = 64) -> None:
        from services.renderer import Renderer

        self.renderer = Renderer(crop_size=crop_size)

    def crops(self, problem: Problem) -> Crops:
        result = self.renderer.render_problem(problem)
        return {name: result.crops(name) for name in result.object_names}


class HttpImages:
    """Fetches crops from the renderer service (`POST {url}/v1/render`)."""

    def __init__(self, url: str, crop_size: int = 64, timeout: float = 30.0) -> None:
        import httpx

        self.client = httpx.Client(base_url=url.rstrip("/"), timeout=timeout)
        self.crop_size = crop_size

    def crops(self, problem: Problem) -> Crops:
        from services.renderer.encode import png_array, unb64

        body = {"problem": problem.model_dump(mode="json"), "crop_size": self.crop_size}
        response = self.client.post("/v1/render", json=body)
        response.raise_for_status()
        objects = response.json()["objects"]
        return {
            name: [png_array(unb64(c)) for c in obj.get("crops") or []]
            for name, obj in objects.items()
        }


@dataclass
class Timings:
    images_s: float = 0.0  # obtaining crops (render or fetch)
    encode_s: float = 0.0  # image encoder + object MLP, once per problem
    plans_s: float = 0.0  # featurising and scoring every plan in one batch
    total_s: float = 0.0


@dataclass
class Scorer:
    model: PigiNet
    images: object = None  # LocalImages | HttpImages; built lazily when None
    device: torch.device = field(default_factory=pick_device)
    name: str = "pigi"
    last: Timings = field(default_factory=Timings)

    def __post_init__(self) -> None:
        self.model.to(self.device).eval()
        self.vocab = Vocabulary(self.model.config.words)

    def features(self, problem: Problem, crops: Crops | None = None) -> ProblemFeatures:
        if crops is None:
            if self.images is None:
                self.images = LocalImages(self.model.config.crop_size)
            crops = self.images.crops(problem)
        return featurize(problem, crops, self.vocab, parents=self.model.config.part_parents)

    @torch.no_grad()
    def object_embeddings(self, feats: ProblemFeatures) -> torch.Tensor:
        batch = collate([Item(feats, [])], with_images=self.model.config.use_images)
        batch = {k: v.to(self.device) for k, v in batch.items()}
        return self.model.encode_objects(batch)

    @torch.no_grad()
    def score_features(
        self, feats: ProblemFeatures, plans: list[TaskPlan], objects: torch.Tensor | None = None
    ) -> list[float]:
        if not plans:
            return []
        c = self.model.config
        if objects is None:
            objects = self.object_embeddings(feats)
        items = [Item(feats, plan_tokens(p, self.vocab, feats)) for p in plans]
        # the same draw for every plan, so a plan's score never depends on its batch-mates
        batch = collate(items, c.max_len, c.use_init, c.use_values, with_images=False, seed=0)
        batch = {k: v.to(self.device) for k, v in batch.items()}
        logits, _ = self.model(batch, objects=objects)
        return torch.sigmoid(logits).cpu().tolist()

    def score(
        self, problem: Problem, plans: list[TaskPlan], crops: Crops | None = None
    ) -> list[float]:
        t0 = time.perf_counter()
        if crops is None and self.model.config.use_images:
            feats = self.features(problem)
        else:
            feats = self.features(problem, crops if crops is not None else _blank(problem))
        t1 = time.perf_counter()
        objects = self.object_embeddings(feats)
        t2 = time.perf_counter()
        scores = self.score_features(feats, plans, objects)
        t3 = time.perf_counter()
        self.last = Timings(t1 - t0, t2 - t1, t3 - t2, t3 - t0)
        return scores


def _blank(problem: Problem) -> Crops:
    """Placeholder crops for a model trained without images (images are then unused)."""
    scene = problem.scene
    names = [b.name for b in scene.bodies] + [r.name for r in scene.regions]
    names += scene.door_names()
    blank = np.zeros((8, 8, 3), np.uint8)
    return {n: [blank] for n in dict.fromkeys(names)}


def load_scorer(model_path: str, renderer_url: str | None = None, device: str = "auto") -> Scorer:
    """A Scorer from a checkpoint file; crops via `renderer_url` if given, else in-process."""
    from services.scorer.checkpoint import load_model

    dev = pick_device(device)
    model, _ = load_model(model_path, dev)
    images = HttpImages(renderer_url, model.config.crop_size) if renderer_url else None
    return Scorer(model=model, images=images, device=dev)
