"""Two robot processes with the same id: the world refuses the second while the first is live."""

from __future__ import annotations

import pytest

from tests.conftest import btfleet_cmd, read_line_with
from world_server.identity import Owners


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_owners_refuse_another_live_instance_and_free_the_id_once_it_is_gone():
    clock, alive = FakeClock(), {"r1"}
    owners = Owners(lambda robot: robot in alive, quiet_s=10.0, clock=clock)
    assert owners.refusal("r1", "a") is None
    owners.registered("r1", "a")
    assert owners.refusal("r1", "a") is None, "the same process registering again is a retry"
    assert "robot id 'r1' is taken" in owners.refusal("r1", "b")
    assert owners.refusal("r1", "") is None, "a registration without an instance is not checked"
    alive.clear()
    clock.now += 5
    assert owners.refusal("r1", "b") is not None, "heard from 5 s ago: still live, though its token is gone"
    owners.heard("r1")
    clock.now += 9.9
    assert owners.refusal("r1", "b") is not None
    clock.now += 0.2
    assert owners.refusal("r1", "b") is None, "no token and silent for 10 s: the id is free"
    owners.registered("r1", "b")
    assert owners.refusal("r1", "a") is not None and owners.refusal("r2", "a") is None


def test_world_refuses_a_second_instance_of_a_registered_id(start_world, robots):
    start_world(lockstep=False)
    first, second = robots("r1"), robots("r1", alive=False)
    assert first.register(instance="p1").accepted
    assert first.register(instance="p1").accepted, "a retry of the same process"
    refused = second.register(instance="p2")
    assert not refused.accepted and refused.field == "robot" and "robot id 'r1' is taken" in refused.error
    assert robots("r2").register(instance="p3").accepted


@pytest.mark.e2e
def test_a_second_btfleet_robot_with_the_same_id_exits_non_zero_in_one_line(
    start_world, spawn, router_endpoint, fleet, tmp_path
):
    start_world(lockstep=False)
    robot = [*btfleet_cmd("robot", "--id", "r1", "--fleet", fleet, "--connect", router_endpoint)]
    first = spawn(robot, env={"BTFLEET_DATA_DIR": str(tmp_path)})
    read_line_with(first, "robot r1 ready", timeout=60)
    assert (tmp_path / fleet / "robot-r1.cid.db").is_file(), "without --cid-db: the fleet's data directory"
    second = spawn(robot)
    assert second.wait(timeout=60) != 0
    second.stderr.seek(0)
    log = second.stderr.read()
    errors = [line for line in log.splitlines() if line.startswith("error")]
    assert len(errors) == 1 and "robot id 'r1' is taken" in errors[0] and "Traceback" not in log, log[-2000:]
    assert errors[0].endswith("after its token is gone)"), f"nothing after the world's reason: {errors[0]!r}"
    assert first.poll() is None, "the first robot keeps running"
