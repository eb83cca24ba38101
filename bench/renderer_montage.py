"""Draw what the model sees of one scene: the full camera view and every object's crop.

Usage: python bench/renderer_montage.py [--problem-set S] [--seed N] [--out PATH]
Writes docs/images/renderer_fridges.png by default.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from services.planner.problems import generate_problem
from services.renderer import Renderer

OUT = Path(__file__).parents[1] / "docs" / "images" / "renderer_fridges.png"


def montage(problem_set: str, seed: int, out: Path) -> Path:
    problem = generate_problem(problem_set, seed)
    result = Renderer().render_problem(problem)
    view = result.views[0]
    names = result.object_names
    cols = min(5, len(names))
    rows = math.ceil(len(names) / cols)
    fig = plt.figure(figsize=(2.2 * cols + 6, max(4.5, 2.3 * rows)))
    grid = fig.add_gridspec(rows, cols + 3)
    full = fig.add_subplot(grid[:, :3])
    full.imshow(view.rgb)
    full.set_title(f"{problem_set} seed {seed}: camera '{view.camera.name}' ({result.renderer})")
    full.axis("off")
    for i, name in enumerate(names):
        ax = fig.add_subplot(grid[i // cols, 3 + i % cols])
        obj = view.objects[name]
        ax.imshow(obj.crop)
        ax.set_title(name if obj.visible else f"{name} (hidden)", fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--problem-set", default="fridge-to-fridge")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    print(montage(args.problem_set, args.seed, args.out))


if __name__ == "__main__":
    main()
