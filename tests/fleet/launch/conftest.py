"""Helpers for the launcher tests: run ``btfleet`` as separate processes, and leave nothing behind.

Every command runs as its own OS process sharing only the run directory, as it
would from another terminal. At the end of each test every run directory under
``tmp_path`` is brought down, and anything its state still names is killed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from fleet.launch import proctab
from fleet.launch.rundir import RunDir
from tests.conftest import REPO, btfleet_cmd

#: Environment for test fleets: the helper scripts import this checkout's ``protocol``.
TEST_ENV = {"PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}


def btfleet(
    *args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 60
) -> subprocess.CompletedProcess:
    """Run one ``btfleet`` command to completion, as a separate process."""
    return subprocess.run(
        btfleet_cmd(*args),
        cwd=cwd,
        env={**os.environ, **TEST_ENV, **(env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def ps_json(run_dir: Path, cwd: Path, liveliness: bool = False) -> dict:
    result = btfleet("ps", "--run-dir", str(run_dir), "--json", *([] if liveliness else ["--no-liveliness"]), cwd=cwd)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def by_name(state: dict) -> dict[str, dict]:
    return {p["name"]: p for p in state["processes"]}


def alive(pid: int | None) -> bool:
    info = proctab.info(pid) if pid else None
    return info is not None and info.state != "Z"


def wait_gone(pids: list[int], timeout: float = 5.0) -> list[int]:
    """Wait until none of ``pids`` lives; return those still alive."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if alive(p)]


def _kill_everything(state_file: Path) -> None:
    try:
        state = json.loads(state_file.read_text())
    except (OSError, ValueError):
        return
    sup = state.get("supervisor", {})
    if sup.get("pid") and proctab.is_same(sup["pid"], sup.get("start_ticks")):
        os.kill(sup["pid"], signal.SIGKILL)
    for proc in state.get("processes", []):
        if proc.get("pid") and proc.get("start_ticks") is not None:
            for member in proctab.group_members(proc["pid"], proc["start_ticks"]):
                try:
                    os.kill(member.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass


@pytest.fixture
def workdir(tmp_path: Path):
    """A directory to run ``btfleet up`` in; every fleet started under it is stopped afterwards."""
    yield tmp_path
    for state_file in tmp_path.rglob("state.json"):
        if RunDir(state_file.parent).supervised():  # a test that failed half-way
            btfleet("down", "--run-dir", str(state_file.parent), cwd=tmp_path, timeout=60)
        _kill_everything(state_file)


def write_fleet(path: Path, text: str) -> Path:
    path.write_text(text)
    return path
