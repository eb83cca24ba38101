"""How every bench ends: its result as JSON on stdout, and in the file asked for.

Benches run as scripts (`python bench/<name>.py`), so this module is imported by its file
name from the script's own directory.
"""

from __future__ import annotations

import json
from pathlib import Path


def emit(result: dict, out: str | Path | None, indent: int = 2) -> None:
    text = json.dumps(result, indent=indent)
    print(text)
    if out:
        path = Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n")


def save_figure(fig, ax, path: str | Path, title: str) -> None:
    """Title and legend `ax`, and write `fig` as a PNG (then close it)."""
    import matplotlib.pyplot as plt

    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
