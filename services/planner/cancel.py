"""Cancelling a running planning job: a flag in Redis that the job checks between plans.

The API sets `pigi:cancel:{job_id}`; the worker, before each task plan it refines, sees
it, marks its rq meta `canceled` and raises `JobCanceled`, so the job stops within one
plan's refinement budget (a worker never kills itself mid-step, and a cancel cannot be
lost to a race with the job's own writes, which go to its rq meta). rq records the
exception as a failure; the API reports a failed job whose meta says `canceled` as
`canceled`, with the reason. The mark is a value: nothing reads the exception's text.
"""

from __future__ import annotations

from redis import Redis
from rq.job import Job

CANCELED = "canceled"  # the rq meta key a job sets as it stops on request


class JobCanceled(Exception):
    """Raised inside a running job whose cancellation was requested."""


def _key(job_id: str) -> str:
    return f"pigi:cancel:{job_id}"


def request_cancel(connection: Redis, job_id: str, ttl: int) -> None:
    connection.set(_key(job_id), 1, ex=ttl)


def cancel_is_requested(connection: Redis, job_id: str) -> bool:
    return bool(connection.exists(_key(job_id)))


def mark_canceled(job: Job) -> None:
    """Record, in the job's own meta, that it stopped because it was asked to."""
    job.meta[CANCELED] = True
    job.save_meta()


def was_canceled(job: Job) -> bool:
    """Whether the job stopped on request (its meta as last read: refresh first)."""
    return job.meta.get(CANCELED) is True
