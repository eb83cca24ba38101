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
