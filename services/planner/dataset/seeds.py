"""Seed ranges: training seeds and the reserved test range never overlap."""

from __future__ import annotations

TEST_SEED_START = 100_000  # evaluation draws only from here on; generation refuses it


class SeedRangeError(ValueError):
    pass


def parse_seeds(text: str, n: int, allow_test: bool = False) -> list[int]:
    """`0:` (from 0, n seeds), `10:40` (that range, at most n) or `3,5,8`."""
    try:
        if ":" in text:
            start_text, _, stop_text = text.partition(":")
            start = int(start_text or 0)
            stop = int(stop_text) if stop_text else start + n
            seeds = list(range(start, min(stop, start + n)))
        else:
            seeds = [int(s) for s in text.split(",") if s.strip()][:n]
    except ValueError:
        raise SeedRangeError(
            f"--seeds: cannot parse {text!r}; use e.g. '0:', '10:40' or '3,5,8'"
        ) from None
    if not seeds:
        raise SeedRangeError(f"--seeds: {text!r} with --n {n} selects no seed")
    if min(seeds) < 0:
        raise SeedRangeError("--seeds: seeds must be >= 0")
    if not allow_test and max(seeds) >= TEST_SEED_START:
        raise SeedRangeError(
            f"--seeds: seeds from {TEST_SEED_START} on are reserved for evaluation; "
            "choose training seeds below it"
        )
    return seeds
