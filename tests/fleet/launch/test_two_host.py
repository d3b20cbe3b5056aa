"""The two-host example of ``deploy/`` on one machine: two routers on different loopback ports.

``two-host-a.toml`` and ``two-host-b.toml`` are brought up (their routers: the world,
station and robot commands belong to other packages) with their ports moved to free
ones through the files' own ``${VAR:-default}`` settings. A publisher on host A's side
reaches ``btfleet protocol spy`` on host B's side, and host A's liveliness tokens show in
host B's ``btfleet ps``: the routers carry everything between the "hosts".
"""

from __future__ import annotations

import json
import time

import pytest

from protocol import keys
from protocol.messages import StepDone
from protocol.transport import Node, TransportSettings
from tests.conftest import REPO, btfleet_cmd, free_port, wait_for
from tests.fleet.launch.conftest import btfleet, by_name, ps_json, wait_gone

pytestmark = pytest.mark.e2e


def test_two_host_example_connects_across_two_routers(workdir, fleet, spawn):
    port_a, port_b = free_port(), free_port()
    env = {"BTFLEET_FLEET": fleet, "BTFLEET_PORT_A": str(port_a), "BTFLEET_PORT_B": str(port_b)}
    # Host B first: its router keeps trying host A until A is up, so the hosts start in any order.
    up_b = btfleet("up", str(REPO / "deploy/two-host-b.toml"), "--only", "router", cwd=workdir, env=env, timeout=90)
    assert up_b.returncode == 0, up_b.stdout + up_b.stderr
    up_a = btfleet("up", str(REPO / "deploy/two-host-a.toml"), "--only", "router", cwd=workdir, env=env, timeout=90)
    assert up_a.returncode == 0, up_a.stdout + up_a.stderr
    run_a, run_b = workdir / "runs" / f"{fleet}-a", workdir / "runs" / f"{fleet}-b"
    assert by_name(ps_json(run_a, workdir))["router"]["state"] == "running"
    assert by_name(ps_json(run_b, workdir))["router"]["state"] == "running"

    # The spy listens on host B's router; a fleet member publishes through host A's router.
    spy = spawn(
        btfleet_cmd("protocol", "spy", "--fleet", fleet, "--connect", f"tcp/127.0.0.1:{port_b}", "--count", "1")
    )
    member = Node(TransportSettings(connect=[f"tcp/127.0.0.1:{port_a}"]), fleet, "robot", "r1")
    try:
        member.declare_alive()

        def heard():
            member.publish(keys.STEP_DONE, StepDone(participant="r1", step=7))
            return spy.poll() is not None

        wait_for(heard, timeout=20, interval=0.1, what="the spy on host B to hear host A")
        line = json.loads(spy.stdout.readline())
        assert line["key"] == f"btfleet/{fleet}/robot/r1/step_done" and line["msg"]["step"] == 7

        # Liveliness crosses the routers too: host B's `ps` (which asks router B) sees robot r1 on A.
        def token_seen():
            state = ps_json(run_b, workdir, liveliness=True)
            return state if "robot/r1" in state.get("other_tokens", []) else None

        state = wait_for(token_seen, timeout=10, interval=0.2, what="r1's token in host B's ps")
        assert state["liveliness_error"] is None
        table = btfleet("ps", "--run-dir", str(run_b), cwd=workdir).stdout
        assert "other live members: robot/r1" in table
    finally:
        member.close()

    pids = []
    for run in (run_b, run_a):
        pids += [p["pid"] for p in ps_json(run, workdir)["processes"]]
        down = btfleet("down", "--run-dir", str(run), cwd=workdir)
        assert down.returncode == 0, down.stderr
    time.sleep(0.1)
    assert wait_gone(pids, 2.0) == []
