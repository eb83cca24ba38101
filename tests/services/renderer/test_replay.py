"""The animated replay: frames spread over the duration asked for, captioned with the
action under way, a violation marked where the validator finds it, GIF (and MP4 where
ffmpeg exists) bytes that decode to what was drawn."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from services.renderer import animation
from services.renderer.animation import CAPTION_BACKGROUND, VIOLATION, EncoderMissing
from services.renderer.camera import CameraSpec
from services.renderer.replay import ReplayOptions, frame_steps, render_replay, replay_camera
from tests.builders import one_fridge_solution

SMALL = ReplayOptions(fps=5, seconds=3, width=96, height=72)


@pytest.fixture(scope="module")
def solution():
    return one_fridge_solution()


@pytest.fixture(scope="module")
def replay(solution):
    return render_replay(solution, SMALL)


def test_frame_steps_spread_from_first_to_last_waypoint():
    assert frame_steps(571, 100)[0] == 0 and frame_steps(571, 100)[-1] == 570
    assert len(frame_steps(571, 100)) == 100
    steps = frame_steps(571, 100)
    assert steps == sorted(steps) and len(set(steps)) == 100
    assert frame_steps(3, 7) == [0, 0, 1, 1, 1, 2, 2]  # fewer waypoints: some repeat
    assert frame_steps(10, 1) == [9]
    assert frame_steps(0, 4) == [0, 0, 0, 0]


def test_frames_fill_the_duration_and_follow_the_plan(solution, replay):
    waypoints = sum(len(s) for s in solution.segments)
    assert replay.waypoints == waypoints and replay.violation is None
    assert len(replay.frames) == 15 and replay.seconds == pytest.approx(3.0)
    assert replay.rendered == 15  # more waypoints than frames: each drawn once
    assert replay.frames[0].step.index == 0
    assert replay.frames[-1].step.index == waypoints - 1
    actions = [str(a) for a in solution.plan.actions]
    assert actions == ["pull(fridge1::door1)", "pick(tomato1)", "place(tomato1, fridge1::space1)"]
    seen = [f.step.action for f in replay.frames]
    assert seen == sorted(seen) and set(seen) == {0, 1, 2}
    for frame in replay.frames:
        assert frame.caption == f"{frame.step.action + 1}/3 {actions[frame.step.action]}"
        assert frame.image.shape == (72, 96, 3) and frame.image.dtype == np.uint8
        assert tuple(frame.image[-1, 0]) == CAPTION_BACKGROUND  # the caption bar
        assert frame.violation is None and tuple(frame.image[0, 0]) != VIOLATION
    assert not np.array_equal(replay.frames[0].image, replay.frames[-1].image)  # it moves


def test_the_gif_plays_for_the_duration(replay):
    gif = Image.open(io.BytesIO(replay.gif()))
    assert gif.format == "GIF" and gif.size == (96, 72) and gif.info["loop"] == 0
    durations = []
    for i in range(gif.n_frames):
        gif.seek(i)
        durations.append(gif.info["duration"])
    assert sum(durations) == 3000  # 15 frames of 200 ms (identical neighbours merged)
    gif.seek(0)
    first = np.asarray(gif.convert("RGB")).astype(int)
    assert np.abs(first - replay.frames[0].image).mean() < 8  # one palette, no dithering


def test_a_short_solution_repeats_waypoints_to_keep_the_duration(solution):
    """Three waypoints over eight frames: each drawn once and shown two or three times
    (the goal then fails at the end, and the last frame says so)."""
    first = solution.segments[0]
    assert first.kind == "base" and len(first.base) > 3
    short = solution.model_copy(
        update={"segments": [first.model_copy(update={"base": first.base[:3]})]}
    )
    result = render_replay(short, ReplayOptions(fps=4, seconds=2, width=64, height=48))
    assert len(result.frames) == 8 and result.seconds == 2.0
    assert [f.step.index for f in result.frames[:-1]] == [0, 0, 1, 1, 1, 1, 2]
    assert result.rendered == 4 and "goal" in result.frames[-1].violation


def test_a_violation_is_marked_on_its_frame_and_held_to_the_end(solution):
    tampered = solution.model_copy(deep=True)
    k, motion = max(  # the pick's longest arm motion: mid-replay
        ((i, s) for i, s in enumerate(tampered.segments) if s.kind == "arm" and s.action == 1),
        key=lambda item: len(item[1]),
    )
    middle = len(motion.arm) // 2
    q = list(motion.arm[middle])
    q[7] += 0.3 if q[7] < 0 else -0.3  # the wrist turns further than one step allows
    motion.arm[middle] = tuple(q)
    result = render_replay(tampered, SMALL)
    assert result.violation and "in one step" in result.violation
    assert f"segment {k}" in result.violation
    marked = [i for i, f in enumerate(result.frames) if f.violation]
    assert marked and marked == list(range(marked[0], len(result.frames)))
    assert 0 < marked[0] < len(result.frames) - 1
    frame = result.frames[marked[0]]
    assert frame.violation == result.violation
    assert frame.step.segment == k and frame.step.waypoint == middle  # posed, then refused
    assert tuple(frame.image[0, 0]) == VIOLATION and tuple(frame.image[-1, -1]) == VIOLATION
    assert all(f.violation is None for f in result.frames[: marked[0]])


def test_a_solution_without_a_plan_is_one_red_frame(solution):
    failed = solution.model_copy(update={"plan": None, "segments": [], "bindings": []})
    result = render_replay(failed, ReplayOptions(fps=2, seconds=1, width=64, height=48))
    assert result.violation.startswith("the solution has no plan")
    assert len(result.frames) == 2 and all(f.violation for f in result.frames)
    assert result.frames[0].caption == "start"


def test_the_camera_is_a_preset_camera_reframed_or_one_given(solution):
    default = replay_camera(solution, ReplayOptions())
    assert default.name == "front" and (default.width, default.height) == (320, 240)
    assert replay_camera(solution, ReplayOptions(camera="front")) == default
    with pytest.raises(KeyError, match=r"no camera 'side'.*front"):
        replay_camera(solution, ReplayOptions(camera="side"))
    with pytest.raises(KeyError, match="unknown camera preset"):
        replay_camera(solution, ReplayOptions(preset="nope"))
    given = CameraSpec(position=(-2.0, 0.0, 1.5), target=(0.3, 0.0, 0.7), width=200, height=100)
    assert replay_camera(solution, ReplayOptions(camera=given)) == given
    assert replay_camera(solution, ReplayOptions(camera=given, width=64)).width == 64


def test_mp4_without_an_encoder_says_what_to_install(monkeypatch, replay):
    monkeypatch.setattr(animation, "ffmpeg", lambda: None)
    with pytest.raises(EncoderMissing, match="ffmpeg"):
        replay.mp4()


@pytest.mark.skipif(animation.ffmpeg() is None, reason="no ffmpeg installed")
def test_mp4_where_ffmpeg_exists(replay):
    mp4 = replay.mp4()
    assert mp4[4:8] == b"ftyp"
