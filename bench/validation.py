"""The validator's replay, timed four ways on the same solutions in one run.

Every solution a planner reports is replayed by the validator first (`validate`), so its
seconds are in every planner's total. The ways:
- `every`: every pair of bodies and every pair of the arm's links at every waypoint;
- `moving`: after a segment's first waypoint only the pairs with a body the segment moves,
  and every pair of the arm's links, the robot loaded with its visual meshes (the
  validator at 189b94f);
- `pruned`: `moving`, and the arm's links only where their boxes meet, and not at all
  where the arm stands as it stood when last found clear;
- `bare`: the validator now: `pruned`, in a World without the robot's visual meshes.

Each way must give the same verdict on every solution (they are checked against each
other here, and in tests/services/planner/test_validator.py).

    python bench/validation.py --problem-set fridge-to-fridge --seeds 400:410 \\
        --out bench/results/validation.json
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from bench_output import emit
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.planner.batch_sorted import PlannerConfig, plan
from services.planner.dataset.generate import code_version
from services.planner.problems import generate_problem
from services.planner.scoring import BaselineScorer
from services.planner.validator import Replay, Violation

WAYS = ("every", "moving", "pruned", "bare")
_CONTACTS, _ROBOT = Replay._contacts, Replay._robot_itself


def _use(way: str) -> None:
    Replay._contacts = _CONTACTS
    Replay._robot_itself = _ROBOT
    if way == "every":
        Replay._contacts = lambda self, handle, moving=None: _CONTACTS(self, handle)
    elif way == "moving":  # `bare` and `pruned` check alike
        Replay._robot_itself = lambda self, every=False: _ROBOT(self, every=True)


def _replay(solution, way: str) -> None:
    with Replay(solution, visuals=way != "bare") as replay:
        replay.run()


def _verdict(solution, way: str) -> str:
    try:
        _replay(solution, way)
    except Violation as violation:
        return str(violation)
    return "valid"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problem-set", default="fridge-to-fridge")
    ap.add_argument("--seeds", default="400:410", help="start:stop")
    ap.add_argument("--repeats", type=int, default=3, help="replays per solution and way")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    start, stop = (int(x) for x in args.seeds.split(":"))
    solutions = []
    for seed in tqdm(range(start, stop), desc="planning"):
        problem = generate_problem(args.problem_set, seed)
        solution = plan(problem, BaselineScorer(), PlannerConfig(seed=0))
        if solution.statistics.success:
            solutions.append(solution)
    seconds: dict[str, list[float]] = {way: [] for way in WAYS}
    verdicts: dict[str, list[str]] = {way: [] for way in WAYS}
    for solution in tqdm(solutions, desc="replaying"):
        for way in WAYS:  # interleaved, so a slow spell of the machine hits each way alike
            _use(way)
            verdicts[way].append(_verdict(solution, way))
            t = time.perf_counter()
            for _ in range(args.repeats):
                _replay(solution, way)
            seconds[way].append((time.perf_counter() - t) / args.repeats)
    _use("bare")
    means = {way: statistics.mean(s) for way, s in seconds.items()} if solutions else {}
    result = {
        "bench": "validation",
        "code": code_version(),
        "problem_set": args.problem_set,
        "seeds": args.seeds,
        "solutions": len(solutions),
        "waypoints_mean": statistics.mean(sum(len(s) for s in x.segments) for x in solutions)
        if solutions
        else None,
        "same_verdicts": all(verdicts[w] == verdicts["every"] for w in WAYS),
        "seconds_mean": {w: round(m, 4) for w, m in means.items()},
        "seconds_median": {w: round(statistics.median(s), 4) for w, s in seconds.items() if s},
        "now_vs_before": round(means["bare"] / means["moving"], 3) if means else None,
        "pruned_vs_moving": round(means["pruned"] / means["moving"], 3) if means else None,
    }
    emit(result, args.out)
    return result


if __name__ == "__main__":
    main()
