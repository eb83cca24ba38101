"""Which epoch a training run keeps: the best by a validation metric (`selection_key`),
that metric optionally averaged over the epochs around each one (`EpochSelection`).

On 119 validation problems a planning metric moves by a tenth from one epoch to the next,
and the best single epoch can be a fluke between worse ones: a run of the shipped recipe
on the rechecked datasets kept its fifth epoch of twenty by 0.59 infeasible plans against
0.61 at its fourteenth, which was better on every other measure (`docs/model.md`,
twenty-seventh look). Averaged over a window, an epoch is kept for where training is, not
for one draw of the validation plans' luck.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

import numpy as np

from services.scorer.metrics import SELECTABLE

T = TypeVar("T")


def selection_key(val: dict, select: str) -> tuple:
    """Larger is better: the selected metric (negated where lower is better), then fewer
    infeasible plans before a feasible one, AUROC, and lower loss."""
    sign = 1.0 if SELECTABLE[select] else -1.0
    return (
        float(np.nan_to_num(sign * val[select], nan=-np.inf)),
        float(np.nan_to_num(-val["infeasible_before_mean"], nan=-np.inf)),
        float(np.nan_to_num(val["auroc"], nan=-np.inf)),
        -val["loss"],
    )


class EpochSelection(Generic[T]):
    """The best epoch by its key, whose first element is averaged over the epochs within
    `window // 2` of it (as many of them as the run has; its own key breaks ties). An
    epoch is decided once the epochs after it in its window are in, so `add` answers for
    an earlier epoch when the window is wider than 1, and `finish` for the last ones.

    Each epoch comes with what to keep of it (`T`: the weights, or a copy of them when the
    decision comes later); `add` and `finish` return that of the epoch that became the
    best, or None."""

    def __init__(self, window: int = 1) -> None:
        if window < 1 or window % 2 == 0:
            raise ValueError(f"select_window: an odd number of epochs, 1 or more, got {window}")
        self.half = window // 2
        self.keys: list[tuple] = []
        self.waiting: deque[tuple[int, T]] = deque()
        self.best: tuple | None = None

    @property
    def immediate(self) -> bool:
        """Whether each epoch is decided as it is added (a window of 1)."""
        return self.half == 0

    def add(self, key: tuple, kept: T) -> T | None:
        self.keys.append(key)
        self.waiting.append((len(self.keys) - 1, kept))
        return self._decide(lambda i: i + self.half < len(self.keys))

    def finish(self) -> T | None:
        return self._decide(lambda i: True)

    def smoothed(self, i: int) -> tuple:
        """Epoch `i`'s key (from 0), its first element averaged over its window."""
        window = self.keys[max(0, i - self.half) : i + self.half + 1]
        return (float(np.mean([k[0] for k in window])), *self.keys[i])

    def _decide(self, ready: Callable[[int], bool]) -> T | None:
        won = None
        while self.waiting and ready(self.waiting[0][0]):
            i, kept = self.waiting.popleft()
            key = self.smoothed(i)
            if self.best is None or key > self.best:
                self.best, won = key, kept
        return won
