"""Every btfleet listener binds to loopback unless told otherwise.

Each real process's sockets are read from /proc: clients (the default mode) listen nowhere; a process
in peer or router mode without ``--listen`` listens on 127.0.0.1 only (Zenoh's own default would be
every interface); ``btfleet router`` without ``--listen`` is on tcp/127.0.0.1:7447; ``btfleet dashboard``
serves 127.0.0.1 and refuses another host without ``--allow-remote`` and a token. The TLS and
access-control checks of ``deploy/zenoh-router.json5`` live in tests/fleet/launch/test_router_config.py.
"""

from __future__ import annotations

import pytest

from protocol.transport import LOOPBACK_LISTEN, TransportSettings
from tests.conftest import btfleet_cmd, wait_for
from tests.reliability.sockets import listening, not_loopback, port_free
from tests.world_server.conftest import ARENA


def test_peer_and_router_sessions_default_to_loopback():
    for mode in ("peer", "router"):
        cfg = TransportSettings(mode=mode).zenoh_config()
        assert cfg.get_json("listen/endpoints") == f'["{LOOPBACK_LISTEN[mode]}"]'
    told = TransportSettings(mode="peer", listen=["tcp/0.0.0.0:7999"]).zenoh_config()
    assert told.get_json("listen/endpoints") == '["tcp/0.0.0.0:7999"]'


def _world(fleet, endpoint, *extra):
    return btfleet_cmd("world", "--fleet", fleet, "--connect", endpoint, "--map", str(ARENA), *extra)


def _station(fleet, endpoint, tmp_path, *extra):
    return btfleet_cmd(
        "station", "--fleet", fleet, "--connect", endpoint, "--id", "s1", "--pose", "2,8",
        "--bounds", "0,0,20,10", "--db", str(tmp_path / "s1.db"), *extra,
    )  # fmt: skip


@pytest.mark.e2e
def test_processes_listen_on_loopback_only(procs, router_endpoint, fleet, tmp_path):
    started = {
        "world (client)": procs(_world(fleet, router_endpoint), "world-client"),
        "world (peer)": procs(_world(fleet, router_endpoint, "--mode", "peer"), "world-peer"),
        "station (peer)": procs(_station(fleet, router_endpoint, tmp_path, "--mode", "peer"), "station-peer"),
    }
    started["world (client)"].wait_line("world ready")
    started["world (peer)"].wait_line("world ready")
    started["station (peer)"].wait_line("station s1 ready")
    assert listening(started["world (client)"].pid) == [], "a client session should not listen at all"
    for name in ("world (peer)", "station (peer)"):
        pid = started[name].pid
        wait_for(lambda pid=pid: listening(pid), timeout=5, what=f"{name} to listen")
        assert not not_loopback(pid), f"{name} listens beyond loopback: {listening(pid)}"


@pytest.mark.e2e
def test_robot_and_dashboard_listen_on_loopback_only(procs, router_endpoint, fleet):
    common = ["--fleet", fleet, "--connect", router_endpoint]
    world = procs(_world(fleet, router_endpoint), "world")
    world.wait_line("world ready")
    robot = procs(btfleet_cmd("robot", "--id", "r1", *common), "robot")
    dashboard = procs(btfleet_cmd("dashboard", *common, "--port", "0"), "dashboard")
    line = dashboard.wait_line("dashboard ready", timeout=60)
    assert "http://127.0.0.1:" in line
    pid = dashboard.pid
    wait_for(lambda: listening(pid), timeout=10, what="the dashboard to listen")
    assert not not_loopback(pid), f"the dashboard listens beyond loopback: {listening(pid)}"
    wait_for(lambda: "registered" in robot.stderr() or not robot.alive(), timeout=60, what="the robot to register")
    assert robot.alive(), robot.stderr()[-2000:]
    assert listening(robot.pid) == [], "a robot (a client) should not listen at all"


def test_dashboard_refuses_a_remote_bind_without_a_token():
    from typer.testing import CliRunner

    from cli import app

    result = CliRunner().invoke(app, ["dashboard", "--host", "0.0.0.0", "--connect", "tcp/127.0.0.1:1"])
    assert result.exit_code == 2 and "--allow-remote" in result.output, result.output


@pytest.mark.e2e
def test_router_listens_on_loopback_by_default(procs):
    if not port_free(7447):
        pytest.skip("port 7447 is taken on this machine (another router runs); the default cannot be tried")
    router = procs(btfleet_cmd("router"), "router")
    line = router.wait_line("router ready")
    assert "tcp/127.0.0.1:7447" in line
    assert listening(router.pid) and not not_loopback(router.pid), listening(router.pid)
