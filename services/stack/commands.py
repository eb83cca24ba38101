"""The command line of each service process, in one place.

The local stack (services.stack.stack) spawns exactly these, and docker-compose.yml runs
the same ones (tests/services/test_stack.py checks that), so "works locally" and "works
in compose" exercise the same entry points. Every service but Redis is started as
`python -m services.stack <service> ...` (services/stack/__main__.py), which does not
depend on how the `pigi` console script is wired.
"""

from __future__ import annotations

import sys
from pathlib import Path

LAUNCHER = ["-m", "services.stack"]
SERVICES = ("redis", "renderer", "scorer", "planner", "worker")
DEFAULT_PORTS = {"redis": 6390, "planner": 8002, "renderer": 8003, "scorer": 8004}


def python_command(service: str, *args: str, python: str | None = None) -> list[str]:
    return [python or sys.executable, *LAUNCHER, service, *args]


def renderer_command(host: str, port: int) -> list[str]:
    return python_command("renderer", "--host", host, "--port", str(port))


def scorer_command(host: str, port: int, model: str, renderer_url: str | None) -> list[str]:
    args = ["--host", host, "--port", str(port), "--model", model]
    if renderer_url:
        args += ["--renderer-url", renderer_url]
    return python_command("scorer", *args)


def planner_command(host: str, port: int) -> list[str]:
    """The API; Redis and the scorer come from PIGI_REDIS_URL / PIGI_PLANNER_SCORER_URL."""
    return python_command("planner", "--host", host, "--port", str(port))


def worker_command(queue: str = "planner") -> list[str]:
    """A worker; Redis from PIGI_REDIS_URL (the scorer URL travels in each job)."""
    return python_command("worker", "--queue", queue)


def supervisor_command(directory: str | Path) -> list[str]:
    """The local stack's supervisor (services.stack.supervisor); not a compose service."""
    return python_command("supervise", "--dir", str(directory))
