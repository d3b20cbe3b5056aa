"""Shared fixtures: free loopback ports, a fleet namespace per test, real Zenoh routers and nodes.

Every test gets its own port and fleet name, so tests can run side by side.
Multicast scouting stays off; endpoints are explicit.
"""

from __future__ import annotations

import itertools
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from protocol.transport import Node, TransportSettings, open_session

REPO = Path(__file__).resolve().parent.parent
_counter = itertools.count()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def fleet(request: pytest.FixtureRequest) -> str:
    """A fleet namespace unique to this test."""
    name = re.sub(r"[^A-Za-z0-9_-]", "-", request.node.name)[:40].strip("-")
    return f"t{os.getpid()}-{next(_counter)}-{name}"


@pytest.fixture(autouse=True, scope="session")
def _data_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Every process the suite starts keeps its default databases in a throw-away data directory, never in
    the checkout or the user's own (``protocol.datadir``); a test that looks there sets its own."""
    path = tmp_path_factory.mktemp("btfleet-data")
    before = os.environ.get("BTFLEET_DATA_DIR")
    os.environ["BTFLEET_DATA_DIR"] = str(path)
    yield path
    if before is None:
        os.environ.pop("BTFLEET_DATA_DIR", None)
    else:
        os.environ["BTFLEET_DATA_DIR"] = before


@pytest.fixture
def router_endpoint() -> Iterator[str]:
    """A real Zenoh router (an in-process router-mode session) on its own loopback port."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_session(TransportSettings(mode="router", listen=[endpoint]))
    yield endpoint
    session.close()


@pytest.fixture
def make_node(router_endpoint: str, fleet: str):
    """Factory for client nodes joined to this test's router and fleet; all closed at the end."""
    nodes: list[Node] = []

    def make(role: str = "client", id_: str = "c1", **settings) -> Node:
        node = Node(TransportSettings(mode="client", connect=[router_endpoint], **settings), fleet, role, id_)
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.close()


def btfleet_cmd(*args: str) -> list[str]:
    """The command line that runs ``btfleet`` from this checkout with the test's interpreter."""
    return [sys.executable, str(REPO / "cli.py"), *args]


def stop_all(procs: list[subprocess.Popen], grace_s: float = 5.0) -> None:
    """SIGTERM every process, then SIGKILL whatever is still running after ``grace_s`` (benches use it too)."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    deadline = time.monotonic() + grace_s
    for proc in procs:
        try:
            proc.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def spawn():
    """Start real OS processes; every one is terminated (then killed) at the end of the test."""
    procs: list[subprocess.Popen] = []

    def start(cmd: list[str], **kwargs) -> subprocess.Popen:
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **kwargs.pop("env", {})}
        # stderr goes to a file: a long-running child logging into an unread pipe would block once the
        # pipe's 64 KiB fill up. ``proc.stderr`` reads that file from its start.
        log = tempfile.NamedTemporaryFile(prefix="btfleet-test-", suffix=".log", delete=False)  # noqa: SIM115
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=log, text=True, **kwargs)
        log.close()
        proc.stderr = open(log.name)  # noqa: SIM115 - closed with the process below
        procs.append(proc)
        return proc

    yield start
    stop_all(procs)
    for proc in procs:
        proc.stderr.close()
        os.unlink(proc.stderr.name)


def wait_for(predicate, timeout: float = 5.0, interval: float = 0.01, what: str = "condition"):
    """Poll ``predicate`` until it returns something truthy; fail the test naming ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def read_line_with(proc: subprocess.Popen, text: str, timeout: float = 10.0) -> str:
    """Read ``proc``'s stdout until a line containing ``text``; fail with its stderr otherwise."""
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sel.select(timeout=0.1):
            line = proc.stdout.readline()
            if text in line:
                return line
            if not line and proc.poll() is not None:
                break
    proc.kill()
    pytest.fail(f"process {proc.args} never printed {text!r}; stderr:\n{proc.stderr.read()[-3000:]}")
