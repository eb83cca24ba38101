"""Seconds per request, by route, as the API itself spends them (`/metrics`).

A client's latency adds what the server never sees: the wait for a CPU before its
request is read, the network, its own event loop. This histogram is the server's share,
from the request's first byte read to its last byte written, so a load test can tell
the two apart (`bench/chaos.py`)."""

from __future__ import annotations

import time

from prometheus_client import CollectorRegistry, Histogram
from starlette.types import ASGIApp, Receive, Scope, Send

BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0)
UNMATCHED = "unmatched"  # a path no route took (a 404), not one label per path


class RequestTiming:
    """ASGI middleware observing each HTTP request into `pigi_planner_request_seconds`,
    labelled by method and route template (`/v1/jobs/{job_id}`), never the raw path."""

    def __init__(self, app: ASGIApp, registry: CollectorRegistry) -> None:
        self.app = app
        self.seconds = Histogram(
            "pigi_planner_request_seconds",
            "Seconds from a request's start to its reply's last byte, in the API",
            ["method", "route"],
            buckets=BUCKETS,
            registry=registry,
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        try:
            await self.app(scope, receive, send)
        finally:
            route = getattr(scope.get("route"), "path", UNMATCHED)
            self.seconds.labels(scope["method"], route).observe(time.perf_counter() - start)
