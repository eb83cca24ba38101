"""The chaos bench's reading of the API's latency histogram (no stack needed)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[2] / "bench"))

from chaos import _histogram_quantile

INF = float("inf")


def test_quantiles_of_what_was_observed_between_two_reads():
    """Only the difference counts (earlier requests are left out), interpolated within
    the bucket the rank falls in, as Prometheus' histogram_quantile."""
    before = {0.001: 5, 0.01: 5, 0.1: 5, INF: 5}
    after = {0.001: 15, 0.01: 95, 0.1: 104, INF: 105}
    assert abs(_histogram_quantile(0.5, before, after) - 0.0055) < 1e-12
    assert _histogram_quantile(0.99, before, after) == 0.1
    assert _histogram_quantile(0.995, before, after) == 0.1  # in +Inf: its lower bound
    assert _histogram_quantile(0.5, after, after) is None  # nothing observed in between
