"""The renderer library: segments name the right objects, hidden means background only,
the same scene and cameras give the same pixels, and the cache gives them back."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.problems import generate_problem
from services.renderer import BACKGROUND, Renderer, cameras_for
from services.renderer.crops import crop_square
from services.renderer.encode import png_array, png_bytes
from services.renderer.segments import ObjectKind, decode
from tests.services.renderer.conftest import tomato_in_fridge


def is_background(image: np.ndarray) -> bool:
    return bool((image == np.array(BACKGROUND, dtype=np.uint8)).all())


@pytest.fixture(scope="module")
def open_result(open_problem):
    return Renderer().render(open_problem.scene, "fridges")


def test_every_planning_object_has_a_segment(open_result):
    kinds = {s.name: s.kind for s in open_result.segments}
    assert kinds == {
        "tomato1": ObjectKind.MOVABLE,
        "table1": ObjectKind.SURFACE,
        "fridge1::space1": ObjectKind.SPACE,
        "fridge1::door1": ObjectKind.DOOR,
    }


def test_door_is_a_segment_apart_from_its_fridge(open_problem, open_result):
    fridge_id = [b.name for b in open_problem.scene.bodies].index("fridge1")
    door, space = open_result.segment("fridge1::door1"), open_result.segment("fridge1::space1")
    assert door.parts == ((fridge_id, 0),)
    assert space.parts == ((fridge_id, -1),)
    view = open_result.views[0]
    door_px = door.pixels(view.mask)
    assert door_px.sum() > 100 and not (door_px & space.pixels(view.mask)).any()
    assert not is_background(view.objects["fridge1::door1"].crop)
    assert not np.array_equal(
        view.objects["fridge1::door1"].crop, view.objects["fridge1::space1"].crop
    )


def test_segmented_images_keep_only_their_object(open_result):
    view = open_result.views[0]
    for segment in open_result.segments:
        obj = view.objects[segment.name]
        pixels = segment.pixels(view.mask)
        assert obj.visible, segment.name
        assert np.array_equal(obj.segmented[pixels], view.rgb[pixels])
        assert is_background(obj.segmented[~pixels])
        assert obj.crop.shape == (64, 64, 3) and obj.crop.dtype == np.uint8


def test_robot_is_not_rendered(open_problem, open_result):
    values = np.unique(open_result.views[0].mask)
    bodies = {decode(int(v))[0] for v in values if v != -1}
    assert bodies == set(range(len(open_problem.scene.bodies)))


def test_occluded_object_is_background_only():
    closed = Renderer().render(tomato_in_fridge(door_angle=0.0).scene, "fridges")
    tomato = closed.views[0].objects["tomato1"]
    assert not tomato.visible and tomato.bbox is None
    assert is_background(tomato.crop) and is_background(tomato.segmented)
    opened = Renderer().render(tomato_in_fridge(door_angle=2.0).scene, "fridges")
    assert opened.views[0].objects["tomato1"].visible


def test_same_scene_same_pixels(open_problem, open_result):
    again = Renderer().render(open_problem.scene, "fridges")
    assert not again.views[0].cached
    assert np.array_equal(again.views[0].rgb, open_result.views[0].rgb)
    assert np.array_equal(again.views[0].mask, open_result.views[0].mask)
    for name in open_result.object_names:
        assert np.array_equal(again.crops(name)[0], open_result.crops(name)[0])


def test_cache_memory_and_disk(open_problem, open_result, tmp_path):
    renderer = Renderer(cache_dir=tmp_path)
    first = renderer.render(open_problem.scene, "fridges")
    assert renderer.render(open_problem.scene, "fridges").views[0].cached
    assert len(list(tmp_path.glob("*.npz"))) == 1
    fresh = Renderer(cache_dir=tmp_path).render(open_problem.scene, "fridges", crop_size=32)
    assert fresh.views[0].cached
    assert np.array_equal(fresh.views[0].rgb, first.views[0].rgb)
    assert fresh.crops("tomato1")[0].shape == (32, 32, 3)


def test_fridges_preset_sees_every_object_of_a_generated_scene():
    problem = generate_problem("table-to-fridge", 7)
    (camera,) = cameras_for("fridges", problem.scene)
    small = camera.resized(320, 240)
    result = Renderer().render(problem.scene, [small])
    assert all(o.visible for o in result.views[0].objects.values())


def test_kitchens_preset_is_a_centre_a_row_and_close_ups():
    problem = generate_problem("fridge-to-fridge", 3)
    cameras = cameras_for("kitchens", problem.scene)
    assert [c.name for c in cameras[:5]] == ["centre", "row1", "row2", "row3", "row4"]
    # no basin or pot in a Fridges scene: close-ups of its first two storage spaces
    assert [c.name for c in cameras[5:]] == ["close-fridge1::space1", "close-fridge2::space1"]


@pytest.mark.parametrize(
    "problem_set",
    [
        "counter-to-storage",
        "counter-to-pot",
        "pot-to-storage",
        "counter-to-sink",
        "sink-to-storage",
    ],
)
def test_kitchens_preset_gives_an_image_for_every_object(problem_set):
    from shared.domain.relations import locate
    from shared.schemas import Category, RegionKind

    problem = generate_problem(problem_set, 2)
    result = Renderer(crop_size=32).render_problem(problem)
    names = [c.camera.name for c in result.views]
    goal_regions = [lit.args[1] for lit in problem.goal]
    assert names[:5] == ["centre", "row1", "row2", "row3", "row4"] and len(names) == 7
    assert f"close-{goal_regions[0]}" in names  # close-ups on the goal region first
    scene = problem.scene
    regions = {r.name for r in scene.regions}
    assert set(result.object_names) == set(scene.movable_names()) | regions | set(
        scene.door_names()
    )
    kinds = {s.name: s.kind for s in result.segments}
    for kind in (ObjectKind.MOVABLE, ObjectKind.SURFACE, ObjectKind.SPACE, ObjectKind.DOOR):
        assert kind in kinds.values()
    for name in result.object_names:
        crops = result.crops(name)
        assert len(crops) == 7 and all(c.shape == (32, 32, 3) for c in crops)
        seen = any(view.objects[name].visible for view in result.views)
        # Only what stands inside a cabinet, a fridge or the covered pot may be out of sight.
        where = locate(scene, name) if kinds[name] == ObjectKind.MOVABLE else None
        enclosed = where is not None and where.kind == RegionKind.SPACE
        enclosed = enclosed and scene.body(where.body).category != Category.SINK
        assert seen or enclosed, name
    # the lid, the basin and the pot's inside are objects of their own
    lid = next(b.name for b in scene.bodies if b.category == Category.LID)
    basin = next(r for r in scene.regions if scene.body(r.body).category == Category.SINK)
    pot = next(r for r in scene.regions if scene.body(r.body).category == Category.POT)
    segments = {s.name: s for s in result.segments}
    parts = [segments[n].parts for n in (lid, basin.name, pot.name)]
    assert len({p for ps in parts for p in ps}) == 3


def test_unknown_preset_names_the_known_ones(open_problem):
    with pytest.raises(KeyError, match="fridges"):
        cameras_for("attic", open_problem.scene)


def test_crop_is_centred_and_padded_at_the_image_edge():
    image = np.zeros((40, 60, 3), dtype=np.uint8)
    image[...] = BACKGROUND
    image[0:10, 0:10] = 255  # a white square in the corner
    crop = crop_square(image, (0, 0, 10, 10), size=30, padding=0.5)
    white = (crop == 255).all(-1)
    rows, cols = np.flatnonzero(white.any(1)), np.flatnonzero(white.any(0))
    assert abs((rows[0] + rows[-1]) / 2 - 14.5) <= 1 and abs((cols[0] + cols[-1]) / 2 - 14.5) <= 1


def test_png_round_trip(open_result):
    crop = open_result.crops("tomato1")[0]
    assert np.array_equal(png_array(png_bytes(crop)), crop)


def test_auto_renderer_says_which_ran_and_segments_alike(open_problem, open_result):
    result = Renderer(renderer="auto").render(open_problem.scene, "fridges")
    assert result.renderer in {"egl", "tiny"}
    for name in open_result.object_names:
        assert result.views[0].objects[name].visible == open_result.views[0].objects[name].visible
