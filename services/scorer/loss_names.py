"""The training losses' names (`pigi train --loss`), kept apart from `losses` so that the
CLI lists them without importing torch."""

from __future__ import annotations

RANKING = ("pairwise", "listwise")
LOSSES = ("bce", *RANKING, *(f"bce+{r}" for r in RANKING))


def check(loss: str) -> None:
    if loss not in LOSSES:
        raise ValueError(f"loss: unknown loss {loss!r}; choose one of {', '.join(LOSSES)}")


def ranking_of(loss: str) -> str | None:
    """The ranking term a loss named in `LOSSES` has (`listwise` of "bce+listwise" and of
    "listwise"), or None (plain "bce")."""
    head, _, rank = loss.partition("+")
    return head if head in RANKING else rank or None
