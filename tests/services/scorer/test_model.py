"""One forward pass: shapes, no NaNs, and the causal mask among plan tokens."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from services.scorer.batch import Item, collate
from services.scorer.features import Vocabulary, featurize, plan_tokens
from services.scorer.model import PigiConfig, PigiNet, shuffled_tags
from shared.schemas import TaskPlan
from tests.builders import one_fridge_problem

SMALL = {"d_model": 32, "d_ff": 64, "cnn_channels": (8, 16), "dropout": 0.0}


def _random_crops(problem, seed=0):
    rng = np.random.default_rng(seed)
    names = ["tomato1", "table1", "fridge1::space1", "fridge1::door1"]
    return {n: [rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)] for n in names}


def _batch(config, plans, problem=None):
    problem = problem or one_fridge_problem(0.0)
    vocab = Vocabulary(config.words)
    feats = featurize(problem, _random_crops(problem), vocab)
    items = [Item(feats, plan_tokens(TaskPlan.parse(p), vocab, feats), 1.0) for p in plans]
    return collate(items, config.max_len), feats


def test_forward_shapes_and_no_nans():
    torch.manual_seed(0)
    config = PigiConfig(**SMALL)
    model = PigiNet(config).eval()
    model.text_table.normal_(generator=torch.Generator().manual_seed(0))
    plans = [
        "pick(tomato1) place(tomato1, fridge1::space1)",
        "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)",
    ]
    batch, feats = _batch(config, plans)
    assert feats.objects[-1] == "fridge1" or "fridge1" in feats.objects
    assert feats.has_image.all()  # fridge1 borrows its space's crops
    logits, loss = model(batch, batch["labels"], pos_weight=2.0)
    assert logits.shape == (2,)
    assert torch.isfinite(logits).all() and torch.isfinite(loss)
    assert batch["kinds"].shape[1] <= config.max_len


def test_causal_mask_among_plan_tokens():
    torch.manual_seed(0)
    config = PigiConfig(**{**SMALL, "n_layer": 1})
    model = PigiNet(config).eval()
    model.text_table.normal_(generator=torch.Generator().manual_seed(1))
    a = "pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"
    b = "pull(fridge1::door1) pick(tomato1) place(tomato1, table1)"
    batch, _ = _batch(config, [a, b])
    _, _, hidden = model(batch, return_hidden=True)
    # the first two plan tokens are the same and cannot see the differing third one
    assert torch.allclose(hidden[0, :2], hidden[1, :2], atol=1e-5)
    assert not torch.allclose(hidden[0, 2], hidden[1, 2], atol=1e-5)


def test_init_literals_dropped_to_max_len():
    config = PigiConfig(**{**SMALL, "max_len": 8})
    batch, feats = _batch(config, ["pick(tomato1) place(tomato1, fridge1::space1)"])
    assert len(feats.init) > 8
    assert batch["ttype"].shape[1] == 8
    assert (batch["ttype"][0] == 3).sum() == 8 - 2 - 1


def test_ablations_build_and_run():
    for flags in ({"use_images": False}, {"use_init": False}, {"use_values": False}):
        config = PigiConfig(**SMALL, **flags)
        batch, _ = _batch(config, ["pick(tomato1) place(tomato1, fridge1::space1)"])
        if not config.use_init:
            batch = collate([Item(*_items(config))], config.max_len, use_init=False)
        logits, _ = PigiNet(config).eval()(batch)
        assert torch.isfinite(logits).all()


def _items(config):
    problem = one_fridge_problem(0.0)
    vocab = Vocabulary(config.words)
    feats = featurize(problem, _random_crops(problem), vocab)
    plan = TaskPlan.parse("pick(tomato1) place(tomato1, fridge1::space1)")
    return feats, plan_tokens(plan, vocab, feats), 1.0


def test_a_part_token_carries_its_body_only_when_asked():
    """`pull(fridge1::door1)` is (pull, door1, fridge1) with part parents, (pull, door1)
    without; checkpoints from before the option load without it."""
    problem = one_fridge_problem(0.0)
    vocab = Vocabulary(PigiConfig().words)
    plan = TaskPlan.parse("pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)")
    for parents, expected in ((True, 3), (False, 2)):
        feats = featurize(problem, _random_crops(problem), vocab, parents=parents)
        pull = plan_tokens(plan, vocab, feats)[0]
        assert len(pull) == expected
        if parents:
            assert pull[2] == (2, feats.index["fridge1"])  # (OBJECT, the body's slot)
        goal = feats.goal[0]  # In(tomato1, fridge1::space1)
        assert (2, feats.index["fridge1"]) in goal or not parents
    old = PigiConfig(part_parents=True).to_dict()
    del old["part_parents"]
    assert PigiConfig.from_dict(old).part_parents is False


def test_door_poses_add_one_init_token_per_door_with_its_pose_value():
    problem = one_fridge_problem(0.0)
    vocab = Vocabulary(PigiConfig().words)
    crops = _random_crops(problem)
    plain = featurize(problem, crops, vocab)
    placed = featurize(problem, crops, vocab, door_poses=True)
    assert len(placed.init) == len(plain.init) + len(problem.scene.door_names())
    assert len(placed.values) == len(plain.values) + len(problem.scene.door_names())
    old = PigiConfig(door_poses=True).to_dict()
    del old["door_poses"]
    assert PigiConfig.from_dict(old).door_poses is False


def test_sizes_add_an_extent_token_per_part_read_only_by_a_model_trained_with_them():
    """Each body, door and region gets an `Extent` token whose value sets the size flag
    and three numbers after the first VALUE_DIM; a model without sizes (as every model
    before them) reads those first VALUE_DIM numbers alone, and scores as it did."""
    from services.scorer.features import featurize_for
    from services.scorer.values import CLEARED_VALUE_DIM, SIZED_VALUE_DIM, VALUE_DIM

    problem = one_fridge_problem(0.0)
    scene = problem.scene
    crops = _random_crops(problem)
    plain_cfg = PigiConfig(**SMALL, door_poses=True)
    sized_cfg = PigiConfig(**SMALL, door_poses=True, sizes=True)
    vocab = Vocabulary(plain_cfg.words)
    plain = featurize_for(plain_cfg, problem, crops, vocab)
    sized = featurize_for(sized_cfg, problem, crops, vocab)
    parts = len(scene.bodies) + len(scene.door_names()) + len(scene.regions)
    assert len(sized.init) == len(plain.init) + parts
    assert plain.values.shape[1] == sized.values.shape[1] == CLEARED_VALUE_DIM
    flags = sized.values[:, VALUE_DIM]
    assert flags.sum() == parts and not sized.values[flags == 1, :VALUE_DIM].any()
    assert not plain.values[:, VALUE_DIM:].any()
    assert (
        (sized.values[flags == 1, VALUE_DIM + 1 :] >= 0)
        & (sized.values[flags == 1, VALUE_DIM + 1 :] <= 1)
    ).all()
    plans = ["pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)"]
    for config, feats in ((plain_cfg, plain), (sized_cfg, sized)):
        torch.manual_seed(0)
        model = PigiNet(config).eval()
        items = [Item(feats, plan_tokens(TaskPlan.parse(p), vocab, feats), 1.0) for p in plans]
        logits, _ = model(collate(items, 64))
        assert torch.isfinite(logits).all()
    assert PigiNet(plain_cfg).value_mlp[0].in_features == VALUE_DIM
    assert PigiNet(sized_cfg).value_mlp[0].in_features == SIZED_VALUE_DIM
    old = sized_cfg.to_dict()
    del old["sizes"]
    assert PigiConfig.from_dict(old).sizes is False


def test_plan_values_put_each_objects_own_values_in_the_action_token():
    """`pull(fridge1::door1)` carries the door's angle (and, with door poses, its panel);
    `pick(tomato1)` the tomato's pose; a region has none."""
    problem = one_fridge_problem(0.7)
    vocab = Vocabulary(PigiConfig().words)
    crops = _random_crops(problem)
    plan = TaskPlan.parse("pull(fridge1::door1) pick(tomato1) place(tomato1, fridge1::space1)")
    plain = plan_tokens(plan, vocab, featurize(problem, crops, vocab))
    feats = featurize(problem, crops, vocab, door_poses=True, plan_values=True)
    pull, pick, place = plan_tokens(plan, vocab, feats)
    values = [i for kind, i in pull if kind == 3]  # VALUE
    assert len(values) == 2 and len(pull) == len(plain[0]) + 2
    assert sorted(feats.values[values][:, :3].argmax(1).tolist()) == [0, 1]  # pose, angle
    assert len(pick) == len(plain[1]) + 1
    assert len(place) == len(plain[2]) + 1  # the item's pose; the space has no value
    old = PigiConfig(plan_values=True).to_dict()
    del old["plan_values"]
    assert PigiConfig.from_dict(old).plan_values is False


def test_plan_slots_tell_an_actions_arguments_apart_and_start_as_the_mean():
    """The mean of an action's elements is the same for `place(a, b)` and `place(b, a)`;
    with `plan_slots` their tokens differ once the projection is trained (it starts at zero,
    so a new model's tokens are the mean's), and goal and init tokens are left as they were."""
    swapped = ["place(tomato1, fridge1::space1)", "place(fridge1::space1, tomato1)"]
    torch.manual_seed(0)
    plain = PigiNet(PigiConfig(**SMALL)).eval()
    torch.manual_seed(0)
    sloted = PigiNet(PigiConfig(**SMALL, plan_slots=True)).eval()
    batch, _ = _batch(plain.config, swapped)
    with torch.no_grad():
        mean = plain.tokens(batch, plain.encode_objects(batch))
        assert torch.allclose(mean[0, 0], mean[1, 0])
        assert torch.allclose(sloted.tokens(batch, sloted.encode_objects(batch)), mean)
        sloted.plan_slot_proj.weight.normal_(generator=torch.Generator().manual_seed(0))
        tokens = sloted.tokens(batch, sloted.encode_objects(batch))
    assert not torch.allclose(tokens[0, 0], tokens[1, 0], atol=1e-3)
    assert torch.allclose(tokens[:, 1:], mean[:, 1:])  # the goal and init tokens
    torch.manual_seed(0)
    context = PigiNet(PigiConfig(**SMALL, context_slots=True)).eval()
    with torch.no_grad():
        context.context_slot_proj.weight.normal_(generator=torch.Generator().manual_seed(0))
        tokens = context.tokens(batch, context.encode_objects(batch))
    assert torch.allclose(tokens[:, 0], mean[:, 0])  # the plan's
    assert not torch.allclose(tokens[:, 1:], mean[:, 1:], atol=1e-3)
    old = PigiConfig(plan_slots=True, context_slots=True).to_dict()
    del old["plan_slots"], old["context_slots"]
    new = PigiConfig.from_dict(old)
    assert new.plan_slots is False and new.context_slots is False


def test_identity_tags_tell_alike_objects_apart():
    """With `object_ids`, two objects with the same crops embed differently (without, the
    same); training tags are distinct within each problem and drawn from the generator."""
    problem = one_fridge_problem(0.0)
    vocab = Vocabulary(PigiConfig().words)
    crop = np.full((64, 64, 3), 90, np.uint8)
    crops = {n: [crop] for n in ("tomato1", "table1", "fridge1::space1", "fridge1::door1")}
    feats = featurize(problem, crops, vocab)
    door, table = feats.index["fridge1::door1"], feats.index["table1"]
    for ids in (True, False):
        torch.manual_seed(0)
        model = PigiNet(PigiConfig(**SMALL, object_ids=ids)).eval()
        emb = model.encode_objects(collate([Item(feats, [])]))
        assert torch.allclose(emb[door], emb[table], atol=1e-3) is not ids
    slots = torch.tensor([0, 1, 2, 0, 1, 2, 3])
    a = shuffled_tags(slots, 128, torch.Generator().manual_seed(0))
    b = shuffled_tags(slots, 128, torch.Generator().manual_seed(0))
    c = shuffled_tags(slots, 128, torch.Generator().manual_seed(1))
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert len(set(a[:3].tolist())) == 3 and len(set(a[3:].tolist())) == 4
    old = PigiConfig(object_ids=True).to_dict()
    del old["object_ids"]
    assert PigiConfig.from_dict(old).object_ids is False


def test_every_scene_category_has_a_phrase():
    """No category of any problem set reaches a new model as `<unknown>`."""
    from services.scorer.vocab import PHRASES
    from shared.schemas.scene import Category

    assert {f"@{c}" for c in Category} <= set(PHRASES)


def test_clearances_give_each_pull_its_value_by_the_pulls_before_it():
    """With `clearances`, a pull's token carries one more value: its clearance given the
    doors of its body the plan pulled before it, so the same pull reads differently after
    another. A model trained with them reads CLEARED_VALUE_DIM numbers; older configs
    have none."""
    from services.planner.problems import generate_problem
    from services.scorer.features import featurize_for
    from services.scorer.values import CLEARED_VALUE_DIM, SIZED_VALUE_DIM
    from shared.domain.door_arcs import FAR, pull_clearance

    problem = generate_problem("fridge-to-fridge", 4)  # fridge2: three shut doors
    rng = np.random.default_rng(0)
    crops = {
        name: [rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)]
        for name in [*problem.scene.door_names(), *(r.name for r in problem.scene.regions)]
    }
    plain_cfg = PigiConfig(**SMALL, door_poses=True, plan_values=True)
    cfg = PigiConfig(**SMALL, door_poses=True, plan_values=True, clearances=True)
    vocab = Vocabulary(cfg.words)
    plain = featurize_for(plain_cfg, problem, crops, vocab)
    feats = featurize_for(cfg, problem, crops, vocab)
    after = TaskPlan.parse("pull(fridge2::door3) pull(fridge2::door1) pick(cheese1)")
    alone = TaskPlan.parse("pull(fridge2::door1) pick(cheese1)")
    fridge2 = problem.scene.body("fridge2")
    door1 = fridge2.doors[0]
    for plan, token, pulled in ((after, 1, ["door3"]), (alone, 0, [])):
        tokens = plan_tokens(plan, vocab, feats)
        pull = tokens[token]
        assert len(pull) == len(plan_tokens(plan, vocab, plain)[token]) + 1
        kind, index = pull[-1]
        assert kind == 3  # VALUE
        row = feats.values[index]
        assert row[SIZED_VALUE_DIM] == 1.0 and not row[:SIZED_VALUE_DIM].any()
        want = min(pull_clearance(fridge2, door1, pulled) / FAR, 1.0)
        assert row[SIZED_VALUE_DIM + 1] == pytest.approx(want)
        assert len(tokens[-1]) == len(plan_tokens(plan, vocab, plain)[-1])  # a pick: none
    assert feats.values[plan_tokens(after, vocab, feats)[1][-1][1], -1] < 0.01
    assert feats.values[plan_tokens(alone, vocab, feats)[0][-1][1], -1] == 1.0
    # a door of another body pulled before does not count, nor the door itself pulled again
    alone_value = plan_tokens(alone, vocab, feats)[0][-1]
    other = TaskPlan.parse("pull(fridge1::door2) pull(fridge2::door1)")
    assert plan_tokens(other, vocab, feats)[1][-1] == alone_value
    twice = TaskPlan.parse("pull(fridge2::door1) pull(fridge2::door1)")
    assert plan_tokens(twice, vocab, feats)[1][-1] == alone_value
    torch.manual_seed(0)
    model = PigiNet(cfg).eval()
    assert model.value_mlp[0].in_features == CLEARED_VALUE_DIM
    logits, _ = model(collate([Item(feats, plan_tokens(after, vocab, feats), 1.0)], 64))
    assert torch.isfinite(logits).all()
    old = cfg.to_dict()
    del old["clearances"]
    assert PigiConfig.from_dict(old).clearances is False
