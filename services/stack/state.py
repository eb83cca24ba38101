"""What the local stack records in `<dir>/stack.json`: its processes, URLs and status.

`up` writes it once (status `starting`, processes not yet started); from then on only the
supervisor writes it (each write replaces the file whole), as it starts processes,
restarts them and gives up on them. `down`, `stack-status` and the tests read it.
`<dir>/held/<name>` marks a process stopped on request (`pigi stack-stop`): the
supervisor leaves it down until the mark goes (`pigi stack-start`).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path


def stack_dir() -> Path:
    return Path(os.environ.get("PIGI_STACK_DIR") or "build/stack")


def state_file(directory: Path | None = None) -> Path:
    return (directory or stack_dir()) / "stack.json"


def held_dir(directory: Path) -> Path:
    return Path(directory) / "held"


@dataclass(frozen=True)
class RestartPolicy:
    """When the supervisor restarts a process that exited, and when it gives up.

    An exit within `min_uptime` seconds of starting is a quick exit; the restart waits
    `backoff` seconds doubled for each quick exit in a row (at most `max_backoff`), and
    after `max_quick_exits` in a row the process is left down (`gave-up`): it is broken,
    not unlucky. A process that ran longer is restarted after `backoff`.
    """

    backoff: float = 0.5
    max_backoff: float = 30.0
    min_uptime: float = 10.0
    max_quick_exits: int = 5

    def delay(self, quick_exits: int) -> float:
        return min(self.backoff * 2**quick_exits, self.max_backoff)

    def gives_up(self, quick_exits: int) -> bool:
        return quick_exits >= self.max_quick_exits


@dataclass
class Proc:
    """One supervised process: what to run, and how it is doing."""

    name: str
    cmd: list[str]
    log: str
    url: str | None = None
    # how the supervisor knows it started: "redis", an HTTP path on `url`, or None
    ready: str | None = None
    # CPU priority (nice, also of its session's autogroup): the workers plan at a lower one
    # than the services, so a planning pool never starves the API's answers
    nice: int = 0
    pid: int = 0
    started: str = ""  # /proc start time of `pid`, to recognise the same process later
    state: str = "starting"  # starting, up, backoff, gave-up, held
    restarts: int = 0
    quick_exits: int = 0  # exits in a row within the policy's min_uptime of starting
    last_exit: str | None = None  # "exit 1", "killed by SIGKILL"
    note: str | None = None  # why it was left down


@dataclass
class StackState:
    dir: str
    redis_url: str
    planner_url: str
    scorer_url: str | None
    renderer_url: str | None
    model: str | None
    workers: int
    processes: list[Proc]
    persist: bool = True  # Redis keeps an append-only file under <dir>/redis
    timeout: float = 120.0  # seconds for every service to become healthy
    policy: RestartPolicy = field(default_factory=RestartPolicy)
    status: str = "starting"  # starting, up, failed, unsupervised (the supervisor stopped)
    error: str | None = None  # why it failed to come up
    supervisor: Proc | None = None

    @classmethod
    def read(cls, path: Path) -> StackState:
        data = json.loads(Path(path).read_text())
        data["processes"] = [Proc(**p) for p in data["processes"]]
        if data.get("supervisor"):
            data["supervisor"] = Proc(**data["supervisor"])
        if data.get("policy"):
            data["policy"] = RestartPolicy(**data["policy"])
        return cls(**data)

    def write(self, path: Path) -> None:
        """Replace the file whole, so a reader never sees half of it."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(asdict(self), indent=1) + "\n")
        os.replace(tmp, path)

    def process(self, name: str) -> Proc:
        for p in self.processes:
            if p.name == name:
                return p
        raise KeyError(f"no process {name!r} in the stack ({', '.join(self.names())})")

    def names(self) -> list[str]:
        return [p.name for p in self.processes]
