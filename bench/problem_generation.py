"""Problem generation: seconds per problem, generation failures, and collisions found when
each problem is rebuilt from its JSON in a fresh World, per problem set.

    python bench/problem_generation.py --seeds 30 --out bench/results/problem_generation.json
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_output import emit

from services.planner.problems import PROBLEM_SETS, SamplingFailed, generate_problem
from shared.schemas import Problem
from shared.world import World


def measure(problem_set: str, seeds: range) -> dict:
    seconds, failures, colliding = [], [], []
    objects = shapes = doors = 0
    for seed in seeds:
        start = time.perf_counter()
        try:
            problem = generate_problem(problem_set, seed)
        except SamplingFailed as err:
            failures.append({"seed": seed, "reason": str(err)})
            continue
        seconds.append(time.perf_counter() - start)
        scene = Problem.model_validate_json(problem.model_dump_json()).scene
        with World(scene) as world:
            if world.collisions():
                colliding.append(seed)
        objects = max(objects, len(scene.object_names()))
        shapes = max(shapes, scene.shape_count())
        doors = max(doors, len(scene.door_names()))
    ordered = sorted(seconds)
    return {
        "problems": len(seeds),
        "generated": len(seconds),
        "failures": failures,
        "collision_free_rate": (len(seconds) - len(colliding)) / max(len(seconds), 1),
        "colliding_seeds": colliding,
        "seconds_median": round(statistics.median(seconds), 4),
        "seconds_p95": round(ordered[int(0.95 * (len(ordered) - 1))], 4),
        "seconds_max": round(ordered[-1], 4),
        "max_objects": objects,
        "max_shapes": shapes,
        "max_doors": doors,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--sets", default=",".join(PROBLEM_SETS), help="comma-separated")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    sets = [s for s in args.sets.split(",") if s]
    if any(s not in PROBLEM_SETS for s in sets):
        parser.error(f"--sets: known problem sets are {', '.join(PROBLEM_SETS)}")
    results = {
        "machine": platform.platform(),
        "seeds": args.seeds,
        "sets": {s: measure(s, range(args.seeds)) for s in sets},
    }
    emit(results, args.out)


if __name__ == "__main__":
    main()
