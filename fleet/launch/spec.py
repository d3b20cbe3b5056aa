"""What the supervisor is told to run: one resolved ``ProcessSpec`` per OS process.

A spec is plain data (a msgspec Struct), so a plan can be written to the run
directory as JSON and read back by the supervisor daemon. Fleet files expand
into specs (``fleetfile``); ``btfleet run`` can build them directly.
"""

from __future__ import annotations

from typing import Literal

import msgspec

RestartPolicy = Literal["no", "on-failure", "always"]
RESTART_POLICIES: tuple[str, ...] = ("no", "on-failure", "always")


class Ready(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    """When a started process counts as ready: a line in its log, or a TCP port that accepts.

    With neither, a process is ready as soon as it has started.
    """

    line: str | None = None
    tcp: str | None = None
    timeout_s: float = 15.0


class ProcessSpec(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    """One supervised process, fully resolved: argv, environment additions, log path, policy."""

    name: str
    argv: list[str]
    log: str
    group: str = ""
    #: Added to (and overriding) the supervisor's own environment.
    env: dict[str, str] = {}
    cwd: str | None = None
    restart: RestartPolicy = "no"
    #: Restarts in a row (without a run of ``backoff_reset_s``) before the process is given up as failed.
    max_restarts: int = 5
    backoff_s: float = 0.5
    backoff_max_s: float = 30.0
    #: A run at least this long resets the back-off and the count of restarts in a row.
    backoff_reset_s: float = 10.0
    ready: Ready | None = None
    #: Names of processes that must be ready before this one starts.
    after: list[str] = []
    #: Liveliness token ``role/id`` this process holds in its fleet (for ``btfleet ps``), if any.
    alive: str | None = None
    #: Stop stage: stages stop in reverse order, the processes of one stage together.
    stage: int = 0

    def backoff_delay(self, streak: int) -> float:
        """Seconds to wait before restart number ``streak`` (1-based) of a run of failures."""
        return min(self.backoff_s * 2 ** max(0, streak - 1), self.backoff_max_s)


class Plan(msgspec.Struct, forbid_unknown_fields=True, frozen=True):
    """Everything a supervisor needs: the fleet's name, where it connects, and its processes in start order."""

    name: str
    run_dir: str
    processes: list[ProcessSpec]
    connect: list[str] = []
    stop_grace_s: float = 5.0
    source: str = ""
