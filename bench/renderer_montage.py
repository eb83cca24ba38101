"""Draw what the model sees of one scene: the camera views and every object's crop.

Usage: python bench/renderer_montage.py [--problem-set S] [--seed N] [--out PATH]
       python bench/renderer_montage.py --kitchens   # docs/images/kitchens_<set>.png, each set
Writes docs/images/renderer_fridges.png by default. With several cameras (the kitchens
preset) the first view is drawn large, the others beside it, and each object's crop is
the one from the camera that sees most of it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from services.planner.problems import KITCHENS_SETS, generate_problem
from services.renderer import Renderer

IMAGES = Path(__file__).parents[1] / "docs" / "images"
OUT = IMAGES / "renderer_fridges.png"
KITCHENS_SEED = 7


def montage(problem_set: str, seed: int, out: Path) -> Path:
    problem = generate_problem(problem_set, seed)
    result = Renderer().render_problem(problem)
    views = result.views
    names = result.object_names
    cols = min(6 if len(views) > 1 else 5, len(names))
    rows = math.ceil(len(names) / cols)
    extra = len(views) - 1  # the other views, in a strip under the first
    strip_rows = math.ceil(extra / 3) if extra else 0
    fig = plt.figure(figsize=(2.2 * cols + 6, max(4.5, 2.3 * rows, 3.6 + 1.5 * strip_rows)))
    grid = fig.add_gridspec(max(rows, 2 + strip_rows), cols + 3)
    full = fig.add_subplot(grid[: (2 if extra else rows), :3] if extra else grid[:, :3])
    full.imshow(views[0].rgb)
    goal = ", ".join(f"{lit.predicate}({', '.join(map(str, lit.args))})" for lit in problem.goal)
    full.set_title(
        f"{problem_set} seed {seed}: camera '{views[0].camera.name}' ({result.renderer})\n"
        f"goal {goal}",
        fontsize=9,
    )
    full.axis("off")
    for k, view in enumerate(views[1:]):
        ax = fig.add_subplot(grid[2 + k // 3, k % 3])
        ax.imshow(view.rgb)
        ax.set_title(view.camera.name, fontsize=8)
        ax.axis("off")
    for i, name in enumerate(names):
        best = max(views, key=lambda v: v.objects[name].pixels)
        obj = best.objects[name]
        ax = fig.add_subplot(grid[i // cols, 3 + i % cols])
        ax.imshow(obj.crop)
        title = name if any(v.objects[name].visible for v in views) else f"{name} (hidden)"
        ax.set_title(title, fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80 if extra else 90)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--problem-set", default="fridge-to-fridge")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--kitchens", action="store_true", help="one montage per Kitchens set")
    args = parser.parse_args()
    if args.kitchens:
        for problem_set in KITCHENS_SETS:
            print(montage(problem_set, KITCHENS_SEED, IMAGES / f"kitchens_{problem_set}.png"))
        return
    print(montage(args.problem_set, args.seed, args.out))


if __name__ == "__main__":
    main()
