"""Cancelling a job: one mark in Redis per job, whose first writer wins.

`pigi:cancel:{job_id}` is written only while it is unset (check and write in one Lua
script, so they are atomic), with one of two values:

* `requested` (`request_cancel`, by the API's DELETE): the job is asked to stop. It looks
  as it starts, before each task plan it refines, and as it ends (`close`); seeing the
  mark, it records `canceled` in its rq meta and raises `JobCanceled`.
* `closed` (`close`, by the job as it ends, with a plan, without, or raising): no cancel
  is accepted any more, and a DELETE from then on is refused (409), because the job will be
  reported as it ended.

So whichever comes first decides, and both sides learn which: a DELETE that answers 200
means the job ends `canceled` (even one that found its plan after the mark was set), and
a job that ended first is never reported canceled. rq records `JobCanceled` as a failure;
the API reports a failed job whose meta says `canceled` as `canceled`. The mark and the
meta are values: nothing reads an exception's text.

A job whose worker died after `close` is run again (a retry): `reopen` clears the
`closed` mark as the new attempt starts, so it can be canceled again.
"""

from __future__ import annotations

from redis import Redis
from rq.job import Job

CANCELED = "canceled"  # the rq meta key a job sets as it stops on request
REQUESTED, CLOSED = "requested", "closed"

# Sets KEYS[1] to ARGV[1] (TTL ARGV[2] seconds) unless it is set; returns the value it holds.
_SET_UNLESS_SET = """
local held = redis.call('GET', KEYS[1])
if held then return held end
redis.call('SET', KEYS[1], ARGV[1], 'EX', ARGV[2])
return ARGV[1]
"""
_DELETE_IF = """
if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end
return 0
"""


class JobCanceled(Exception):
    """Raised inside a running job whose cancellation was requested."""


def _key(job_id: str) -> str:
    return f"pigi:cancel:{job_id}"


def _first_write(connection: Redis, job_id: str, value: str, ttl: int) -> str:
    held = connection.register_script(_SET_UNLESS_SET)(
        keys=[_key(job_id)], args=[value, max(1, int(ttl))]
    )
    return held.decode() if isinstance(held, bytes) else str(held)


def request_cancel(connection: Redis, job_id: str, ttl: int) -> bool:
    """Ask the job to stop. True: it will end `canceled`; False: it is ending (or ended)
    on its own, and will be reported as it ended."""
    return _first_write(connection, job_id, REQUESTED, ttl) == REQUESTED


def close(connection: Redis, job_id: str, ttl: int) -> bool:
    """The job is ending: refuse cancels from now on. False if one came first: then the
    job must stop as canceled."""
    return _first_write(connection, job_id, CLOSED, ttl) == CLOSED


def reopen(connection: Redis, job_id: str) -> None:
    """A new attempt starts: a `closed` left by an attempt whose worker died is cleared."""
    connection.register_script(_DELETE_IF)(keys=[_key(job_id)], args=[CLOSED])


def cancel_is_requested(connection: Redis, job_id: str) -> bool:
    return connection.get(_key(job_id)) == REQUESTED.encode()


def mark_canceled(job: Job) -> None:
    """Record, in the job's own meta, that it stopped because it was asked to."""
    job.meta[CANCELED] = True
    job.save_meta()


def was_canceled(job: Job) -> bool:
    """Whether the job stopped on request (its meta as last read: refresh first)."""
    return job.meta.get(CANCELED) is True
