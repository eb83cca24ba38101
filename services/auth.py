"""The optional bearer token of the services, as their clients send it.

One token for all three services, `PIGI_API_TOKEN`: the services require it when it is
set (services/api_guard.py), and every client of theirs (the `pigi` client, the planner's
scorer client, the scorer's renderer client) sends it. Clients take it as an argument and
default to the environment, so a process configured for the stack talks to it as is.
"""

from __future__ import annotations

import os

TOKEN_ENV = "PIGI_API_TOKEN"


def token_from_env() -> str | None:
    """`$PIGI_API_TOKEN`, or None when unset or empty."""
    return os.environ.get(TOKEN_ENV) or None


def resolve_token(token: str | None) -> str | None:
    """A client's token: the one given, else the environment's; "" sends none."""
    return token_from_env() if token is None else (token or None)


def bearer_headers(token: str | None) -> dict[str, str]:
    """The Authorization header for `token`; none without one."""
    return {"Authorization": f"Bearer {token}"} if token else {}
