"""What the model studies (ablations, leave-one-asset-out) share: one training budget for
every model they compare, the labelled data loaded once, and a resumable table of rows.

Each row is one trained model, written to `<out>/<study>.json` as soon as it is done, so a
stopped study resumes where it was; a row made with another budget, or on datasets whose
labels have changed since (a recheck pass, a regenerated set), is trained again.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # torch comes with the data, not with the CLI's parsers
    from services.scorer.data import Example


@dataclass(frozen=True)
class Budget:
    """The training every model of a study gets: the shipped model's architecture and
    sequence length, with fewer negatives per problem and a time cap, so a study of
    several models fits in well under an hour on this CPU."""

    epochs: int = 30
    max_minutes: float | None = 5.0
    seed: int = 0
    threads: int | None = None
    max_len: int = 48
    irrelevant_per_problem: int | None = 16
    select: str = "balanced_accuracy"
    loss: str = "bce"
    batch_problems: int = 8
    model: dict = field(default_factory=dict)  # PigiConfig overrides shared by every model
    balance_datasets: bool = False  # as `pigi train --balance-datasets`
    step_weight: float = 0.0  # as `pigi train --step-loss`
    calibrate: bool = True  # as `pigi train` (off: `--no-calibrate`)

    def train_config(self, datasets: list[str], out: Path, model: dict, progress: bool):
        from services.scorer.train import TrainConfig

        return TrainConfig(
            datasets=list(datasets),
            out=str(out),
            epochs=self.epochs,
            max_minutes=self.max_minutes,
            seed=self.seed,
            threads=self.threads,
            select=self.select,
            loss=self.loss,
            batch_problems=self.batch_problems,
            irrelevant_per_problem=self.irrelevant_per_problem,
            balance_datasets=self.balance_datasets,
            step_weight=self.step_weight,
            calibrate=self.calibrate,
            progress=progress,
            model={"max_len": self.max_len, **self.model, **model},
        )


@dataclass(frozen=True)
class Study:
    datasets: tuple[str, ...]
    out: Path  # where <name>.json and <name>.png go, e.g. docs/results/
    checkpoints: Path  # where the study's models go (not committed)
    budget: Budget = Budget()
    progress: bool = True

    def signature(self) -> dict:
        """What a row must have been made with to be reused on resume."""
        budget = asdict(self.budget)
        # off: rows from before the option reused (they were made without it)
        for option in ("balance_datasets", "step_weight", "calibrate"):
            if not budget[option]:
                del budget[option]
        signature = {
            "datasets": list(self.datasets),
            "labels": [dataset_digest(d) for d in self.datasets],
            "budget": budget,
        }
        return json.loads(json.dumps(signature))  # as it reads back from the file


def dataset_digest(dataset: str | Path) -> str:
    """The first 16 hex digits of the sha256 of a dataset's problem records (its
    `problems.jsonl.gz`, written byte for byte alike for alike records), so a study's rows
    are never resumed on labels they were not trained on."""
    from services.scorer.data import records_file

    return hashlib.sha256(records_file(dataset).read_bytes()).hexdigest()[:16]


def load_data(study: Study) -> tuple[list[Example], dict]:
    """The labelled examples of every dataset, with their cached crops."""
    from services.scorer.model import PigiConfig
    from services.scorer.train import load_examples

    return load_examples(list(study.datasets), PigiConfig().crop_size, study.progress)


def train_one(
    study: Study, name: str, examples: list[Example], crops: dict, model: dict | None = None
) -> tuple[Path, dict]:
    """Train one model of the study on `examples`; returns its checkpoint and progress."""
    from services.scorer.train import train

    path = study.checkpoints / f"{name}.pt"
    cfg = study.budget.train_config(list(study.datasets), path, model or {}, study.progress)
    return path, train(cfg, examples=examples, crops=crops)


class Rows:
    """The study's results table, one row per model, kept on disk after every row."""

    def __init__(self, path: Path, signature: dict):
        self.path, self.signature = path, signature
        self.rows: dict[str, dict] = {}
        if path.exists():
            data = json.loads(path.read_text())
            if data.get("signature") == signature:
                self.rows = {r["name"]: r for r in data.get("rows", [])}

    def done(self, name: str) -> bool:
        return name in self.rows

    def put(self, row: dict) -> None:
        self.rows[row["name"]] = row
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        body = {"signature": self.signature, "rows": list(self.rows.values())}
        tmp.write_text(json.dumps(body, indent=1) + "\n")
        tmp.replace(self.path)

    def ordered(self, names: list[str]) -> list[dict]:
        return [self.rows[n] for n in names if n in self.rows]


def headline(metrics: dict) -> dict:
    """The metrics a study reports for one model on one set of problems."""
    keys = ("accuracy", "balanced_accuracy", "auroc", "f1", "top1", "n")
    return {k: metrics.get(k) for k in keys}


def trained(path: Path, progress: dict) -> dict:
    """The row fields every study records of how one of its models was trained."""
    return {
        "best_epoch": progress.get("best_epoch"),
        "epochs_run": progress.get("epochs_run"),
        "seconds": round(progress.get("total_seconds", 0.0), 1),
        "checkpoint": str(path),
    }
