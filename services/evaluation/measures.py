"""The targets' measures, written once: on one evaluation's means (`report`) and on each
resampled set's (`intervals`, NumPy arrays), with the same formulas."""

from __future__ import annotations

from typing import TypeVar

import numpy as np

Number = TypeVar("Number", float, np.ndarray)


def cut(a: Number, b: Number) -> Number:
    """How much smaller a is than b, as a fraction of b."""
    return 1.0 - a / b


def ratio(a: Number, b: Number) -> Number:
    return a / b


def saving_share(b: Number, p: Number, o: Number) -> Number:
    """(B - P) / (B - O): the share of the Oracle's possible saving over a baseline that
    PIGI achieves."""
    return (b - p) / (b - o)
