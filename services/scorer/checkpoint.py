"""Checkpoints: config, weights (with the text table), vocabulary, normalisation, progress,
and the calibration that makes the network's scores odds (`calibration.py`; a file without
one scores with the plain sigmoid).

Everything the server needs is in the one file: `load_model(path)` rebuilds the network
from the stored config and weights alone. An ensemble's file (`save_ensemble`) holds its
members' weights under `members` and their training records under `progress["members"]`;
`load_model` then returns a `PigiEnsemble`.
"""

from __future__ import annotations

import hashlib
import pickle
from pathlib import Path

import torch

from services.scorer.calibration import Calibration
from services.scorer.ensemble import PigiEnsemble
from services.scorer.model import PigiConfig, PigiNet
from services.scorer.values import NORMALISATION
from services.scorer.vocab import phrase

FORMAT = "pigi-scorer/1"


def save_checkpoint(path: str | Path, model: PigiNet, progress: dict) -> None:
    words = model.config.words
    blob = {
        "format": FORMAT,
        "config": model.config.to_dict(),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "vocabulary": {"words": list(words), "phrases": [phrase(w) for w in words]},
        "normalisation": dict(NORMALISATION),
        "progress": progress,
    }
    if model.calibration.fitted:
        blob["calibration"] = model.calibration.to_dict()
    write_checkpoint(path, blob)


def save_ensemble(path: str | Path, members: list[str | Path]) -> dict:
    """One file of the members' checkpoints (single models, one config); returns its blob
    (what is measured of the ensemble joins `progress`, `write_checkpoint`)."""
    if len(members) < 2:
        raise ValueError("members: an ensemble needs at least two checkpoints")
    blobs = [read_checkpoint(m) for m in members]
    for m, b in zip(members, blobs, strict=True):
        if "members" in b:
            raise ValueError(f"members: {m} is an ensemble already; give its members")
        if b["config"] != blobs[0]["config"]:
            raise ValueError(f"members: {m} has another config than {members[0]}")
    records = []
    for m, b in zip(members, blobs, strict=True):
        record = {k: v for k, v in b["progress"].items() if k != "history"}
        records.append({"path": str(m), **record})
    blob = {
        **{k: blobs[0][k] for k in ("format", "config", "vocabulary", "normalisation")},
        "members": [b["model"] for b in blobs],
        "progress": {"members": records},
    }
    write_checkpoint(path, blob)
    return blob


def write_checkpoint(path: str | Path, blob: dict) -> None:
    """Write a checkpoint's blob whole (a reader never sees half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)


def checkpoint_sha256(path: str | Path) -> str:
    """The sha256 of a checkpoint file's bytes (hex): what names a model in a recheck pass,
    the scorer's model id and an evaluation row, each with as many digits as it keeps."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_checkpoint(path: str | Path) -> dict:
    try:
        blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError) as err:
        raise ValueError(f"{path}: not a {FORMAT} checkpoint (torch cannot read it)") from err
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} checkpoint")
    return blob


def load_model(
    path: str | Path, device: str | torch.device = "cpu"
) -> tuple[PigiNet | PigiEnsemble, dict]:
    blob = read_checkpoint(path)
    states = blob["members"] if "members" in blob else [blob["model"]]
    members = []
    for state in states:
        member = PigiNet(PigiConfig.from_dict(blob["config"]))
        member.load_state_dict(state)
        members.append(member)
    model = PigiEnsemble(members) if "members" in blob else members[0]
    model.calibration = Calibration.from_dict(blob.get("calibration"))
    model.to(device).eval()
    return model, blob
