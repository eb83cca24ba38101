"""Checkpoints: config, weights (with the text table), vocabulary, normalisation, progress.

Everything the server needs is in the one file: `load_model(path)` rebuilds the network
from the stored config and weights alone.
"""

from __future__ import annotations

from pathlib import Path

import torch

from services.scorer.model import PigiConfig, PigiNet
from services.scorer.values import NORMALISATION
from services.scorer.vocab import phrase

FORMAT = "pigi-scorer/1"


def save_checkpoint(path: str | Path, model: PigiNet, progress: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    words = model.config.words
    blob = {
        "format": FORMAT,
        "config": model.config.to_dict(),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "vocabulary": {"words": list(words), "phrases": [phrase(w) for w in words]},
        "normalisation": dict(NORMALISATION),
        "progress": progress,
    }
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)


def read_checkpoint(path: str | Path) -> dict:
    blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} checkpoint")
    return blob


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[PigiNet, dict]:
    blob = read_checkpoint(path)
    model = PigiNet(PigiConfig.from_dict(blob["config"]))
    model.load_state_dict(blob["model"])
    model.to(device).eval()
    return model, blob
