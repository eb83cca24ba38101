"""Scoring plans with a trained model: images encoded once per problem, plans in one batch.

`Scorer(model)` implements the planner's scorer protocol (`name`, `score`, and the optional
`prepare`). Crops come from an image source: the renderer library in-process
(`LocalImages`) or the renderer service over HTTP (`HttpImages`). What a problem needs
besides its plans (crops, features, object embeddings) is made once and kept
(`prepared.py`): `prepare(problem)` makes it ahead, in the planner's background thread
while K* runs, and `score` then scores the plans alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from services.scorer.batch import Item, collate, collate_for, collate_plans
from services.scorer.features import (
    ProblemFeatures,
    UnsupportedProblem,
    Vocabulary,
    featurize_for,
    plan_tokens,
)
from services.scorer.model import PigiNet
from services.scorer.prepared import OnceCache, Prepared, problem_digest
from services.scorer.train import pick_device
from shared.schemas import Problem, TaskPlan

Crops = dict[str, list[np.ndarray]]


class LocalImages:
    """Renders in-process with the renderer library. Its view cache is kept small: the
    scorer keeps each problem's crops in its `Prepared`, and a 640x480 view is 2 MB."""

    def __init__(self, crop_size: int = 64, cache_entries: int = 8) -> None:
        from services.renderer import Renderer

        self.renderer = Renderer(crop_size=crop_size, cache_entries=cache_entries)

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
    images_s: float = 0.0  # obtaining crops (render or fetch) and featurising
    encode_s: float = 0.0  # image encoder + object MLP, once per problem
    plans_s: float = 0.0  # featurising and scoring every plan in one batch
    total_s: float = 0.0  # this call, waiting for a preparation in flight included
    prepared: bool = False  # images and encoding were made before this call (times: theirs)


@dataclass
class Scorer:
    model: PigiNet
    images: object = None  # LocalImages | HttpImages; LocalImages when None
    device: torch.device = field(default_factory=pick_device)
    name: str = "pigi"
    probabilities: bool = True  # sigmoid outputs, trained as feasibility odds
    last: Timings = field(default_factory=Timings)
    prepared: OnceCache[Prepared] = field(default_factory=OnceCache)

    def __post_init__(self) -> None:
        self.model.to(self.device).eval()
        self.vocab = Vocabulary(self.model.config.words)
        if self.images is None:  # here, not on first use: two threads may score at once
            self.images = LocalImages(self.model.config.crop_size)

    def features(self, problem: Problem, crops: Crops | None = None) -> ProblemFeatures:
        if crops is None:
            crops = self.images.crops(problem)
        return featurize_for(self.model.config, problem, crops, self.vocab)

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
        tokens = [plan_tokens(p, self.vocab, feats) for p in plans]
        # the same draw for every plan, so a plan's score never depends on its batch-mates
        if c.context_once:
            items = [Item(feats, t) for t in tokens]
            batch = collate_for(c, items, with_images=False, seed=0)
        else:
            batch = collate_plans(feats, tokens, c.max_len, c.use_init, c.use_values, seed=0)
        batch = {k: v.to(self.device) for k, v in batch.items()}
        logits, _ = self.model(batch, objects=objects)
        return self.model.calibration.probabilities(logits).cpu().tolist()

    def make_prepared(self, problem: Problem, crops: Crops | None = None) -> Prepared:
        """Features and object embeddings of `problem`, made now and not kept."""
        t0 = time.perf_counter()
        if crops is None and not self.model.config.use_images:
            crops = _blank(problem)
        feats = self.features(problem, crops)
        views, trained = feats.crops.shape[1], self.model.config.n_cameras
        if self.model.config.use_images and views != trained:
            raise UnsupportedProblem(
                f"problem.problem_set: {problem.problem_set!r} is seen from {views} camera "
                f"views per object; this model was trained on {trained} (score it with a "
                "model trained on that set)"
            )
        t1 = time.perf_counter()
        objects = self.object_embeddings(feats)
        return Prepared(feats, objects, t1 - t0, time.perf_counter() - t1)

    def prepared_for(self, problem: Problem) -> tuple[Prepared, bool]:
        """The problem's features and object embeddings, made once and kept (see
        `prepared.py`), and whether this call made them."""
        return self.prepared.get(problem_digest(problem), lambda: self.make_prepared(problem))

    def prepare(self, problem: Problem) -> Prepared:
        """`prepared_for` for the planner, which calls it beside K*: `score` then finds the
        problem ready."""
        return self.prepared_for(problem)[0]

    def score_timed(
        self, problem: Problem, plans: list[TaskPlan], crops: Crops | None = None
    ) -> tuple[list[float], Timings]:
        """Scores and this call's timings. Given `crops`, they are used as they are and
        nothing is kept."""
        t0 = time.perf_counter()
        if crops is not None:
            prepared, made = self.make_prepared(problem, crops), True
        else:
            prepared, made = self.prepared_for(problem)
        t1 = time.perf_counter()
        scores = self.score_features(prepared.feats, plans, prepared.objects)
        t2 = time.perf_counter()
        return scores, Timings(
            prepared.images_s, prepared.encode_s, t2 - t1, t2 - t0, prepared=not made
        )

    def score(
        self, problem: Problem, plans: list[TaskPlan], crops: Crops | None = None
    ) -> list[float]:
        scores, self.last = self.score_timed(problem, plans, crops)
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
