"""Renderer throughput: images per second, TinyRenderer vs EGL (where the plugin loads).

Two rows per renderer:
- `pipeline`: what a request costs uncached: build the render world, render the Fridges
  preset camera (640x480), segment and cut every object to a 64 px crop;
- `raw_640x480`: RGB + segmentation mask renders in an already built world.

And `replay`: an animated replay of a solution (services/renderer/replay.py) at its
defaults, 10 s at 10 fps, 320x240, TinyRenderer: the validator's replay of every
waypoint, 100 frames drawn with the robot and captioned, the GIF encoded; beside it the
validator alone on the same solution (what the replay costs on top of checking).

Prints JSON and writes bench/results/render.json.
Usage: python bench/render.py [--scenes N] [--cases renderers,replay]
(`--cases replay` measures the replay alone and keeps the file's other rows.)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from bench_output import emit

from services.planner.problems import generate_problem
from services.renderer import Renderer, cameras_for
from services.renderer.crops import DEFAULT_CROP
from services.renderer.engine import RenderWorld

RESULTS = Path(__file__).parent / "results" / "render.json"


def pipeline_row(renderer: str, problems) -> dict:
    pipeline = Renderer(renderer=renderer, cache_entries=0)
    views = crops = 0
    ran = set()
    start = time.perf_counter()
    for problem in problems:
        result = pipeline.render_problem(problem)
        views += len(result.views)
        crops += len(result.views) * len(result.segments)
        ran.add(result.renderer)
    seconds = time.perf_counter() - start
    return {
        "ran": sorted(ran),
        "scenes": len(problems),
        "views_per_s": round(views / seconds, 2),
        "crops_per_s": round(crops / seconds, 2),
        "ms_per_scene": round(1000 * seconds / len(problems), 1),
        "crop_size": DEFAULT_CROP,
    }


def raw_row(renderer: str, problem, frames: int) -> dict:
    (camera,) = cameras_for("fridges", problem.scene)
    camera = camera.resized(640, 480)
    start = time.perf_counter()
    with RenderWorld(problem.scene, renderer) as world:
        built = time.perf_counter() - start
        world.render(camera)  # warm-up (EGL compiles shaders on the first frame)
        start = time.perf_counter()
        for _ in range(frames):
            world.render(camera)
        seconds = time.perf_counter() - start
        ran = world.renderer
    return {
        "ran": ran,
        "frames": frames,
        "images_per_s": round(frames / seconds, 2),
        "ms_per_image": round(1000 * seconds / frames, 1),
        "world_build_s": round(built, 3),
    }


def replay_row(problem_set: str, seed: int) -> dict:
    """The default replay of the baseline planner's solution of one problem."""
    from services.planner.batch_sorted import PlannerConfig, plan
    from services.planner.scoring import BaselineScorer
    from services.planner.validator import validate
    from services.renderer.replay import ReplayOptions, render_replay

    solution = plan(generate_problem(problem_set, seed), BaselineScorer(), PlannerConfig(seed=0))
    if not solution.statistics.success:
        return {"unavailable": f"{problem_set} seed {seed} not solved by the baseline"}
    start = time.perf_counter()
    validate(solution)
    validation = time.perf_counter() - start
    options = ReplayOptions()
    start = time.perf_counter()
    result = render_replay(solution, options)
    drawn = time.perf_counter() - start
    gif = result.gif()
    total = time.perf_counter() - start
    return {
        "problem": f"{problem_set} seed {seed}",
        "plan": str(solution.plan),
        "waypoints": result.waypoints,
        "frames": len(result.frames),
        "seconds_of_video": result.seconds,
        "size": [result.camera.width, result.camera.height],
        "images_drawn": result.rendered,
        "validator_alone_s": round(validation, 2),
        "replay_and_draw_s": round(drawn, 2),
        "gif_encode_s": round(total - drawn, 2),
        "total_s": round(total, 2),
        "ms_per_frame": round(1000 * total / len(result.frames), 1),
        "gif_bytes": len(gif),
        "target_s": 10.0,
        "load_average_1min": round(os.getloadavg()[0], 2),  # other work on the machine
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--cases", default="renderers,replay")
    args = parser.parse_args()
    cases = set(args.cases.split(","))
    report = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    report["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version()}
    if "renderers" in cases:
        problems = [
            generate_problem(("table-to-fridge", "fridge-to-fridge")[i % 2], i)
            for i in range(args.scenes)
        ]
        rows: dict[str, dict] = {}
        for renderer in ("tiny", "egl"):
            try:
                rows[renderer] = {
                    "pipeline": pipeline_row(renderer, problems),
                    "raw_640x480": raw_row(renderer, problems[0], args.frames),
                }
            except RuntimeError as err:
                rows[renderer] = {"unavailable": str(err)}
        report["renderers"] = rows
        report["note"] = (
            "EGL here is Mesa llvmpipe (software GL, no GPU): faster per frame at 640x480 but "
            "its plugin load per render world makes uncached requests slower than TinyRenderer"
        )
    if "replay" in cases:
        report["replay"] = replay_row("table-to-fridge", 100001)
    emit(report, RESULTS, indent=1)


if __name__ == "__main__":
    main()
