"""What scoring a problem's plans needs besides the plans, made once per problem.

A problem's crops, features and object embeddings do not depend on its plans, so the
scorer makes them once (`Prepared`) and keeps them in a bounded LRU keyed by a digest of
the problem (its scene, goal and problem set): the planner's later batches, a rerun of
the same problem and the scorer service's repeated requests skip rendering and encoding.
Each entry is made once even when two threads ask at the same time (the planner's
background preparation and its `score`): the second waits for the first's result.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Generic, TypeVar

import torch

from services.scorer.features import ProblemFeatures
from shared.schemas import Problem

T = TypeVar("T")


@dataclass(frozen=True)
class Prepared:
    feats: ProblemFeatures
    objects: torch.Tensor  # (O, d_model) object embeddings, on the scorer's device
    images_s: float  # obtaining crops (render or fetch) and featurising
    encode_s: float  # image encoder + object MLP


def problem_digest(problem: Problem) -> str:
    """sha256 of the problem's JSON: two problems share an entry only when their scenes,
    goals and problem sets (hence cameras) are the same."""
    return hashlib.sha256(problem.model_dump_json().encode()).hexdigest()


class OnceCache(Generic[T]):
    """A bounded LRU whose values are each computed once; a failed computation is not kept
    (the next asker tries again)."""

    def __init__(self, max_entries: int = 32) -> None:
        self.max_entries = max_entries
        self._entries: OrderedDict[str, Future[T]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: str, compute: Callable[[], T]) -> tuple[T, bool]:
        """The value for `key` and whether this call computed it (False: it was kept, or
        another thread was computing it and this call waited)."""
        with self._lock:
            future = self._entries.get(key)
            mine = future is None
            if mine:
                future = self._entries[key] = Future()
                self.misses += 1
                while len(self._entries) > max(self.max_entries, 0):
                    self._entries.popitem(last=False)
            else:
                self._entries.move_to_end(key)
                self.hits += 1
        if not mine:
            return future.result(), False
        try:
            value = compute()
        except BaseException as err:
            with self._lock:
                if self._entries.get(key) is future:
                    del self._entries[key]
            future.set_exception(err)
            raise
        future.set_result(value)
        return value, True

    def __contains__(self, key: str) -> bool:
        with self._lock:
            return key in self._entries

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)
