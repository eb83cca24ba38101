"""Scoring with the problem prepared ahead gives today's scores: the batched plan tensors
equal `collate`'s, crops cut from the object's window equal crops of the segmented view,
the shipped model scores as the plain recipe does, and the preparation is kept per scene
(made once, never shared between two scenes, each made once when two threads ask)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
import torch

from services.planner.problems import generate_problem
from services.planner.task_planning import plan_topk
from services.renderer import Renderer
from services.renderer.crops import background, crop_square, segment_image
from services.scorer.batch import Item, collate, collate_for, collate_plans
from services.scorer.checkpoint import load_model
from services.scorer.features import Vocabulary, featurize, plan_tokens
from services.scorer.inference import LocalImages, Scorer
from services.scorer.model import PigiConfig
from services.scorer.prepared import OnceCache, problem_digest
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem

SHIPPED = Path(__file__).resolve().parents[3] / "models" / "fridges.pt"
PLANS = [
    "pick(tomato1) place(tomato1, fridge1::space1)",
    "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
    "pick(tomato1) place(tomato1, table1) pick(tomato1) place(tomato1, fridge1::space1)",
]


class CountingImages:
    """The in-process renderer, counting the scenes it is asked for."""

    def __init__(self) -> None:
        self.local = LocalImages()
        self.asked: list[str] = []

    def crops(self, problem):
        self.asked.append(problem_digest(problem))
        return self.local.crops(problem)


@pytest.fixture(scope="module")
def model(loadable):
    path, _ = loadable
    return load_model(path, torch.device("cpu"))[0]


def _plain_crops(problem) -> dict[str, list[np.ndarray]]:
    """Today's recipe: segment the whole view, then crop it."""
    result = Renderer().render_problem(problem)
    crops = {}
    for segment in result.segments:
        per_camera = []
        for view in result.views:
            pixels = segment.pixels(view.mask)
            box = view.objects[segment.name].bbox
            per_camera.append(
                background((64, 64, 3))
                if box is None
                else crop_square(segment_image(view.rgb, pixels), box, 64, 0.15)
            )
        crops[segment.name] = per_camera
    return crops


def _plain_scores(scorer: Scorer, problem, plans: list[TaskPlan]) -> list[float]:
    """Today's path: plain crops, features, and one `collate` item per plan."""
    c = scorer.model.config
    feats = featurize(
        problem,
        _plain_crops(problem),
        scorer.vocab,
        parents=c.part_parents,
        door_poses=c.door_poses,
        plan_values=c.plan_values,
    )
    with torch.no_grad():
        objects = scorer.model.encode_objects(collate([Item(feats, [])]))
        items = [Item(feats, plan_tokens(p, scorer.vocab, feats)) for p in plans]
        batch = collate_for(c, items, with_images=False, seed=0)
        logits, _ = scorer.model(batch, objects=objects)
    return scorer.model.calibration.probabilities(logits).tolist()


@pytest.mark.parametrize("seed", [100003, 7])
def test_window_crops_equal_crops_of_the_segmented_view(seed):
    problem = generate_problem("fridge-to-fridge", seed)
    result = Renderer().render_problem(problem)
    plain = _plain_crops(problem)
    assert plain.keys() == set(result.object_names)
    for name, crops in plain.items():
        for ours, theirs in zip(result.crops(name), crops, strict=True):
            assert np.array_equal(ours, theirs), name


@pytest.mark.parametrize(("max_len", "use_values"), [(48, True), (12, True), (9, False), (6, True)])
def test_collate_plans_gives_collates_tensors(max_len, use_values):
    """Long budgets keep every init literal; short ones draw per plan length; at 6 the
    longest plans keep none."""
    problem = generate_problem("table-to-fridge", 100003)
    vocab = Vocabulary(PigiConfig().words)
    crops = {n: [np.zeros((8, 8, 3), np.uint8)] for n in problem.scene.movable_names()}
    feats = featurize(problem, crops, vocab)
    plans = [TaskPlan.parse(p) for p in _some_plans(problem)]
    tokens = [plan_tokens(p, vocab, feats) for p in plans]
    ours = collate_plans(feats, tokens, max_len, use_values=use_values, seed=0)
    theirs = collate(
        [Item(feats, t) for t in tokens], max_len, use_values=use_values, with_images=False, seed=0
    )
    assert ours.keys() == theirs.keys()
    for key, value in theirs.items():
        assert value.dtype == ours[key].dtype and torch.equal(value, ours[key]), key


def test_prepared_scores_equal_plain_scores(model):
    problem = one_fridge_problem(0.0)
    plans = [TaskPlan.parse(p) for p in PLANS]
    scorer = Scorer(model=model, device=torch.device("cpu"))
    plain = _plain_scores(scorer, problem, plans)
    scorer.prepare(problem)
    prepared = scorer.score(problem, plans)
    assert scorer.last.prepared
    fresh = Scorer(model=model, device=torch.device("cpu")).score(problem, plans)
    given = scorer.score(problem, plans, crops=LocalImages().crops(problem))
    for scores in (prepared, fresh, given):
        assert np.allclose(scores, plain, rtol=0, atol=1e-6), (scores, plain)
    # one plan at a time scores as in the batch (each plan's init draw is its own)
    alone = [scorer.score(problem, [p])[0] for p in plans]
    assert np.allclose(alone, prepared, rtol=0, atol=1e-5)


@pytest.mark.skipif(not SHIPPED.exists(), reason="no shipped checkpoint")
def test_shipped_model_scores_as_todays_path():
    model, _ = load_model(SHIPPED, torch.device("cpu"))
    scorer = Scorer(model=model, device=torch.device("cpu"))
    problem = generate_problem("table-to-fridge", 100003)
    plans = plan_topk(problem, k=30).plans
    scorer.prepare(problem)
    assert np.allclose(
        scorer.score(problem, plans), _plain_scores(scorer, problem, plans), rtol=0, atol=1e-5
    )


def test_a_scene_is_rendered_once_and_never_shared(model):
    images = CountingImages()
    scorer = Scorer(model=model, images=images, device=torch.device("cpu"))
    shut, ajar = one_fridge_problem(0.0), one_fridge_problem(1.2)
    plans = [TaskPlan.parse(p) for p in PLANS]
    scorer.prepare(shut)
    scorer.score(shut, plans)
    scorer.score(shut, plans[:1])
    assert images.asked == [problem_digest(shut)]
    scorer.score(ajar, plans)
    assert images.asked == [problem_digest(shut), problem_digest(ajar)]
    door = scorer.prepare(shut).feats, scorer.prepare(ajar).feats
    i, j = (f.index["fridge1::door1"] for f in door)
    assert not np.array_equal(door[0].crops[i], door[1].crops[j])
    assert len(images.asked) == 2


def test_the_cache_is_bounded():
    cache: OnceCache[int] = OnceCache(max_entries=2)
    for key in "abc":
        cache.get(key, lambda: 1)
    assert len(cache) == 2 and "a" not in cache and "c" in cache


def test_two_threads_asking_at_once_make_it_once():
    cache: OnceCache[int] = OnceCache()
    started, release, made = threading.Event(), threading.Event(), []

    def slow() -> int:
        started.set()
        release.wait(5)
        made.append(1)
        return 7

    results = []
    first = threading.Thread(target=lambda: results.append(cache.get("k", slow)))
    first.start()
    started.wait(5)
    second = threading.Thread(target=lambda: results.append(cache.get("k", slow)))
    second.start()
    release.set()
    first.join(5)
    second.join(5)
    assert made == [1]
    assert sorted(results) == [(7, False), (7, True)]


def test_a_failed_preparation_is_not_kept():
    cache: OnceCache[int] = OnceCache()

    def broken() -> int:
        raise ConnectionError("renderer down")

    with pytest.raises(ConnectionError):
        cache.get("k", broken)
    assert cache.get("k", lambda: 3) == (3, True)


def _some_plans(problem) -> list[str]:
    """Plans of several lengths over the problem's objects (K*-free, for speed)."""
    item = problem.goal[0].args[0]
    region = problem.goal[0].args[1]
    fridge = region.split("::")[0]
    doors = [f"{fridge}::{d.name}" for d in problem.scene.body(fridge).doors]
    table = next(r.name for r in problem.scene.regions if r.kind == "surface")
    pulls = " ".join(f"pull({d})" for d in doors)
    return [
        f"pick({item}) place({item}, {region})",
        f"{pulls} pick({item}) place({item}, {region})",
        f"pick({item}) place({item}, {table}) pick({item}) place({item}, {region})",
        f"pull({doors[0]}) pick({item}) place({item}, {region})",
    ]
