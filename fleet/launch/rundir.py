"""The run directory: where a supervised fleet keeps its plan, state, lock and logs.

Everything another terminal needs is here, so ``ps``, ``logs`` and ``down`` work
without the shell that ran ``up``:

- ``plan.json``: the resolved processes (written by ``up``, read by the supervisor);
- ``state.json``: the supervisor's view of every process, replaced atomically on each change;
- ``supervisor.lock``: held (``flock``) by the living supervisor, so "is it running?" never guesses;
- ``supervisor.log`` and ``logs/<process>.log``.
"""

from __future__ import annotations

import fcntl
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import msgspec

from fleet.launch.spec import Plan


class RunDir:
    """Paths and atomic reads/writes of one run directory."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path).resolve()

    @property
    def plan_file(self) -> Path:
        return self.path / "plan.json"

    @property
    def state_file(self) -> Path:
        return self.path / "state.json"

    @property
    def lock_file(self) -> Path:
        return self.path / "supervisor.lock"

    @property
    def supervisor_log(self) -> Path:
        return self.path / "supervisor.log"

    def exists(self) -> bool:
        return self.plan_file.exists() or self.state_file.exists()

    # -- files -------------------------------------------------------------------
    def _replace(self, target: Path, data: bytes) -> None:
        """Write to a temporary file beside ``target`` and rename it over: readers see old or new, never half."""
        self.path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=f".{target.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def write_plan(self, plan: Plan) -> None:
        self._replace(self.plan_file, msgspec.json.format(msgspec.json.encode(plan), indent=2) + b"\n")

    def read_plan(self) -> Plan:
        return msgspec.json.decode(self.plan_file.read_bytes(), type=Plan)

    def write_state(self, state: dict[str, Any]) -> None:
        self._replace(self.state_file, json.dumps(state, indent=2).encode() + b"\n")

    def read_state(self) -> dict[str, Any] | None:
        try:
            return json.loads(self.state_file.read_text())
        except (OSError, ValueError):
            return None

    # -- the supervisor's lock ---------------------------------------------------
    def acquire(self, timeout: float = 1.0) -> int | None:
        """Take the supervisor lock; return its fd (keep it open while supervising) or None if it is held.

        Retries for ``timeout`` seconds: a ``ps`` that peeks at the lock holds it for a moment.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    return None
                time.sleep(0.05)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return fd

    def supervised(self) -> bool:
        """Whether a living supervisor holds this run directory."""
        if not self.lock_file.exists():
            return False
        fd = os.open(self.lock_file, os.O_RDONLY | os.O_CLOEXEC)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)
        return False

    def log_of(self, name: str) -> Path | None:
        """The log file of process ``name`` (or of the supervisor), from the plan."""
        if name == "supervisor":
            return self.supervisor_log
        try:
            plan = self.read_plan()
        except (OSError, ValueError, msgspec.DecodeError):
            return None
        for spec in plan.processes:
            if spec.name == name:
                return Path(spec.log)
        return None
