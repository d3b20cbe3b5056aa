"""The Supervisor as a library (as ``btfleet run`` uses it): readiness, order, policies, start-up failure, stop."""

from __future__ import annotations

import sys
import time

import pytest

from fleet.launch import ProcessSpec, Ready, Supervisor
from tests.conftest import REPO, btfleet_cmd, free_port
from tests.fleet.launch.conftest import TEST_ENV, alive, wait_gone

pytestmark = pytest.mark.e2e
PY = sys.executable


def spec(tmp_path, name: str, argv: list[str], **kw) -> ProcessSpec:
    return ProcessSpec(name=name, argv=argv, log=str(tmp_path / f"{name}.log"), cwd=str(REPO), env=TEST_ENV, **kw)


@pytest.fixture
def supervisors():
    made: list[Supervisor] = []

    def make(*specs: ProcessSpec) -> tuple[Supervisor, list[tuple[str, str]]]:
        events: list[tuple[str, str]] = []
        sup = Supervisor(specs, on_event=lambda name, text: events.append((name, text)))
        made.append(sup)
        return sup, events

    yield make
    for sup in made:
        sup.stop(grace_s=1)


def test_tcp_readiness_orders_the_start(tmp_path, supervisors):
    port = free_port()
    router = spec(tmp_path, "router", btfleet_cmd("router", "--listen", f"tcp/127.0.0.1:{port}"),
                  ready=Ready(tcp=f"127.0.0.1:{port}", timeout_s=30))  # fmt: skip
    client = spec(tmp_path, "client", [PY, "-c", "print('client ran')"], after=["router"])
    sup, events = supervisors(router, client)
    assert sup.wait_started(timeout=40) is None
    sup.poll()
    names = [(n, t.split()[0]) for n, t in events]
    assert names.index(("router", "ready")) < names.index(("client", "started"))
    assert sup.procs["router"].state == "running" and alive(sup.procs["router"].pid)
    status = {s["name"]: s for s in sup.status()}
    assert status["router"]["restarts"] == 0 and status["router"]["pid"] == sup.procs["router"].pid


def test_a_process_never_ready_fails_the_start_and_its_dependents_never_start(tmp_path, supervisors):
    never = spec(
        tmp_path, "never", [PY, "-m", "tests.fleet.launch.procs.stubborn"], ready=Ready(line="nope", timeout_s=1.0)
    )
    after = spec(tmp_path, "after", [PY, "-c", "print('should not run')"], after=["never"])
    sup, _ = supervisors(never, after)
    error = sup.wait_started(timeout=20)
    assert error is not None and error.startswith("never failed to start: not ready after 1 s (waited for line 'nope')")
    assert sup.procs["after"].state == "pending" and sup.procs["after"].pid is None
    assert wait_gone([sup.procs["never"].pid], 2.0) == [], "a process that is not ready in time is killed"
    assert not (tmp_path / "after.log").exists()


def test_always_restarts_even_a_clean_exit_until_the_limit(tmp_path, supervisors):
    runs = tmp_path / "runs.txt"
    once = spec(tmp_path, "once", [PY, "-m", "tests.fleet.launch.procs.crasher", str(runs), "0"],
                restart="always", max_restarts=2, backoff_s=0.05)  # fmt: skip
    sup, events = supervisors(once)
    sup.wait_started(timeout=20)
    deadline = time.monotonic() + 30
    while sup.procs["once"].state != "failed" and time.monotonic() < deadline:
        sup.poll()
        time.sleep(0.05)
    proc = sup.procs["once"]
    assert proc.state == "failed" and proc.restarts == 2 and proc.exit_code == 0
    assert len(runs.read_text().split()) == 3
    assert ("once", "exited with status 0; gave up after 2 restarts in a row") in events


def test_stop_kills_what_ignores_sigterm_after_the_grace_period(tmp_path, supervisors):
    stubborn = spec(tmp_path, "stubborn", [PY, "-m", "tests.fleet.launch.procs.stubborn"],
                    ready=Ready(line="stubborn ready", timeout_s=30))  # fmt: skip
    sup, events = supervisors(stubborn)
    assert sup.wait_started(timeout=40) is None
    pid = sup.procs["stubborn"].pid
    sup.stop(grace_s=0.5)
    assert not alive(pid) and sup.procs["stubborn"].state == "stopped"
    assert ("stubborn", "still running after 0.5 s: SIGKILL") in events
    assert ("stubborn", "stopped (killed by SIGKILL)") in events


def test_unknown_dependency_and_duplicate_names_are_refused(tmp_path):
    with pytest.raises(ValueError, match="waits for unknown nope"):
        Supervisor([spec(tmp_path, "a", [PY], after=["nope"])])
    with pytest.raises(ValueError, match="duplicate process name 'a'"):
        Supervisor([spec(tmp_path, "a", [PY]), spec(tmp_path, "a", [PY])])


def test_a_router_on_a_port_in_use_is_not_restarted_and_says_why_without_rust_paths(tmp_path, supervisors):
    """``address in use`` is not a failure a restart fixes: the router exits EX_CONFIG and stays failed."""
    import socket

    from protocol.transport import EXIT_CONFIG

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        router = spec(tmp_path, "router", btfleet_cmd("router", "--listen", f"tcp/127.0.0.1:{port}"),
                      restart="on-failure", backoff_s=0.05, ready=Ready(line="router ready", timeout_s=30))  # fmt: skip
        sup, events = supervisors(router)
        error = sup.wait_started(timeout=40)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:  # a restart, had there been one, would be due within 0.05 s
            sup.poll()
            time.sleep(0.05)
    proc = sup.procs["router"]
    assert error is not None and proc.state == "failed" and proc.exit_code == EXIT_CONFIG and proc.restarts == 0
    said = [text for name, text in events if name == "router" and "not restarted" in text]
    assert len(said) == 1 and said[0].startswith(
        f"exited with status {EXIT_CONFIG} (a configuration error: not restarted)"
    )
    assert "Address already in use" in said[0] and "\n" not in said[0]  # the cause, in the one line
    log = (tmp_path / "router.log").read_text()
    assert "Address already in use (os error 98)" in log and ".rs:" not in log and ".cargo" not in log
