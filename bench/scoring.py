"""Scoring speed: 100 plans of one Fridges problem, batched vs one plan at a time.

Images (render + encode) are timed apart from plan scoring. Uses a checkpoint when given
(--model), else a freshly initialised default-size model (speed does not depend on the
weights). Prints JSON and writes bench/results/scoring.json.

    .venv/bin/python bench/scoring.py [--model models/fridges.pt] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch

from services.planner.problems import generate_problem
from services.scorer.checkpoint import load_model
from services.scorer.inference import LocalImages, Scorer
from services.scorer.model import PigiConfig, PigiNet
from services.scorer.train import pick_device
from shared.schemas import TaskPlan


def candidate_plans(problem, n: int) -> list[TaskPlan]:
    """n task plans (the K* plans of the problem, repeated if it has fewer)."""
    from services.planner.task_planning import plan_topk

    plans = plan_topk(problem, k=n).plans
    return [plans[i % len(plans)] for i in range(n)]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model")
    parser.add_argument("--problem-set", default="table-to-fridge")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--plans", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="bench/results/scoring.json")
    parser.add_argument(
        "--threads", type=int, default=1, help="torch CPU threads (1: no contention)"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    device = pick_device()
    torch.manual_seed(0)
    if args.model:
        model, _ = load_model(args.model, device)
    else:
        model = PigiNet(PigiConfig())
    scorer = Scorer(model=model, device=device)
    problem = generate_problem(args.problem_set, args.seed)
    plans = candidate_plans(problem, args.plans)

    t0 = time.perf_counter()
    crops = LocalImages(model.config.crop_size).crops(problem)
    render_s = time.perf_counter() - t0
    feats = scorer.features(problem, crops)

    def timed(fn) -> list[float]:
        fn()  # warm-up
        out = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
        return out

    encode = timed(lambda: scorer.object_embeddings(feats))
    objects = scorer.object_embeddings(feats)
    batched = timed(lambda: scorer.score_features(feats, plans, objects))
    one_by_one = timed(lambda: [scorer.score_features(feats, [p], objects) for p in plans])
    result = {
        "bench": "scoring",
        "device": str(device),
        "cpu": platform.processor() or platform.machine(),
        "torch_threads": torch.get_num_threads(),
        "model": args.model or "untrained default PigiConfig",
        "d_model": model.config.d_model,
        "problem": f"{args.problem_set}:{args.seed}",
        "objects": len(feats.objects),
        "plans": len(plans),
        "repeats": args.repeats,
        "images": {
            "render_s": render_s,
            "encode_median_s": statistics.median(encode),
        },
        "plans_after_images": {
            "batched_median_s": statistics.median(batched),
            "one_at_a_time_median_s": statistics.median(one_by_one),
            "speedup": statistics.median(one_by_one) / statistics.median(batched),
        },
        "target": "batched 100 plans < 0.1 s on CPU after images are in hand",
    }
    text = json.dumps(result, indent=2)
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
