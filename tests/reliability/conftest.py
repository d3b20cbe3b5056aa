"""Fixtures for reliability tests: real processes whose output goes to files (a flood of log lines must not
block a pipe), and a raw Zenoh client session for the fuzzer."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

from protocol.transport import TransportSettings, open_session
from tests.conftest import REPO
from tests.factories import closing


class Proc:
    """A spawned btfleet process with its stdout and stderr in files."""

    def __init__(self, cmd: list[str], out: Path, env: dict | None = None) -> None:
        self.out, self.err = out.with_suffix(".out"), out.with_suffix(".err")
        self.popen = subprocess.Popen(
            cmd,
            cwd=REPO,
            env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
            stdout=self.out.open("w"),
            stderr=self.err.open("w"),
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stdout(self) -> str:
        return self.out.read_text()

    def stderr(self) -> str:
        return self.err.read_text()

    def wait_line(self, text: str, timeout: float = 20.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.stdout().splitlines():
                if text in line:
                    return line
            if not self.alive():
                break
            time.sleep(0.05)
        pytest.fail(f"{self.popen.args} never printed {text!r}; stderr:\n{self.stderr()[-3000:]}")

    def stop(self, timeout: float = 5.0) -> int:
        if self.alive():
            self.popen.terminate()
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return self.popen.returncode


@pytest.fixture
def procs(tmp_path):
    """Start processes logging to ``tmp_path``; every one is stopped at the end."""

    def start(cmd: list[str], name: str, env: dict | None = None) -> Proc:
        return Proc(cmd, tmp_path / name, env)

    yield from closing(start, Proc.stop)


@pytest.fixture
def raw_session(router_endpoint):
    """A plain Zenoh client session on this test's router (the fuzzer speaks raw bytes)."""
    session = open_session(TransportSettings(mode="client", connect=[router_endpoint]))
    yield session
    session.close()
