"""The training losses' names (`pigi train --loss`), kept apart from `losses` so that the
CLI lists them without importing torch."""

from __future__ import annotations

RANKING = ("pairwise", "listwise")
LOSSES = ("bce", *RANKING, *(f"bce+{r}" for r in RANKING))


def check(loss: str) -> None:
    if loss not in LOSSES:
        raise ValueError(f"loss: unknown loss {loss!r}; choose one of {', '.join(LOSSES)}")
