"""What every `pigi` subcommand shares: the one-line user error and argument checks."""

from __future__ import annotations

import argparse
from collections.abc import Callable


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def bounded_int(low: int, high: int | None = None, what: str = "") -> Callable[[str], int]:
    """An argparse type: an integer in [low, high]."""

    def check(text: str) -> int:
        value = int(text)
        if value < low or (high is not None and value > high):
            span = f">= {low}" if high is None else f"{what} ({low}-{high})".strip()
            raise argparse.ArgumentTypeError(f"must be {span}, got {value}")
        return value

    check.__name__ = "integer"  # argparse's word for a value that is not one
    return check


def positive_float(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


positive = bounded_int(1)
non_negative = bounded_int(0)
port = bounded_int(1, 65535, "a port number")
port_or_any = bounded_int(0, 65535, "a port number")  # 0: let the system pick a free one


def odd_positive(text: str) -> int:
    """An odd integer >= 1 (a window centred on its middle)."""
    value = positive(text)
    if value % 2 == 0:
        raise argparse.ArgumentTypeError(f"must be odd, got {value}")
    return value


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def unit_interval(text: str) -> float:
    """A number from 0 to 1 (a score threshold)."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not between 0 and 1")
    return value


def open_unit_interval(text: str) -> float:
    """A number strictly between 0 and 1 (a decay per step)."""
    value = _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not strictly between 0 and 1")
    return value
