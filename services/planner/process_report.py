"""What a supervisor tells the planner API about the processes it keeps running.

The local stack's supervisor (services/stack/supervisor.py) restarts a process that dies
and publishes, per process, its restart count and state to one Redis hash, `KEY`; the
planner API exports them on `/metrics` (`pigi_stack_process_restarts_total`,
`pigi_stack_process_given_up`). Under compose, Docker restarts containers and nothing is
published here. The planner owns the key; the stack only writes through `publish`.
"""

from __future__ import annotations

from pydantic import BaseModel, ValidationError
from redis import Redis

KEY = "pigi:stack:processes"


class ProcessReport(BaseModel):
    name: str
    restarts: int = 0
    state: str = "up"  # up, backoff (waiting to restart), gave-up, held (stopped on request)


def publish(connection: Redis, reports: list[ProcessReport]) -> None:
    """Replace what was published (one transaction: a reader never sees half of it)."""
    with connection.pipeline() as pipe:
        pipe.delete(KEY)
        if reports:
            pipe.hset(KEY, mapping={r.name: r.model_dump_json() for r in reports})
        pipe.execute()


def read(connection: Redis) -> list[ProcessReport]:
    reports = []
    for raw in connection.hgetall(KEY).values():
        try:
            reports.append(ProcessReport.model_validate_json(raw))
        except ValidationError:
            continue
    return sorted(reports, key=lambda r: r.name)
