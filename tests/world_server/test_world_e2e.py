"""A real world process: dynamic obstacles, lockstep reproducibility and participants, real ROS maps,
bad commands, free-running speed."""

from __future__ import annotations

import math
import time

import pytest

from protocol import encode, keys
from protocol.messages import Pose, StepDone, VelocityCommand, WorldMetrics
from protocol.transport import Envelope, Node, TransportSettings
from tests.world_server.conftest import shared_maps, step_all

pytestmark = pytest.mark.e2e


def test_dynamic_obstacles_move_and_are_seen(start_world, robots):
    start_world("--obstacles", "3", "--seed", "5")
    r = robots("r1")
    assert r.register(spawn=Pose(x=7.0, y=6.8, theta=-math.pi / 2)).accepted  # just above the zone
    r.step(None)  # step 0's snapshot went out before this robot subscribed
    seen, first = 0, None
    for _ in range(120):
        state = r.step(None)
        snap = next((s for s in reversed(r.snapshots) if s.step == state.step), None)
        assert snap is not None, f"no snapshot of step {state.step}"
        assert len(snap.obstacles) == 3
        first = first or snap
        for ob in snap.obstacles:
            dx, dy = ob.x - state.pose.x, ob.y - state.pose.y
            dist = math.hypot(dx, dy)
            if dist - ob.radius > state.scan.range_max - 0.1:
                continue
            bearing = math.atan2(dy, dx) - state.pose.theta
            scan = state.scan
            i = round((math.remainder(bearing, math.tau) - scan.angle_min) / scan.angle_increment) % len(scan.ranges)
            assert scan.ranges[i] <= dist - ob.radius + 0.05, f"obstacle {ob.id} at {dist:.2f} m not in the scan"
            seen += 1
    moved = [math.hypot(a.x - b.x, a.y - b.y) for a, b in zip(first.obstacles, r.snapshots[-1].obstacles, strict=True)]
    assert max(moved) > 1.0, f"obstacles barely moved: {moved}"
    assert seen > 50, "obstacles within range should show in the scan"


def _run_lockstep(start_world, robots, tag: str, seed: str) -> list[tuple]:
    proc = start_world("--seed", seed, "--expect", "2", "--map", "paper")
    a, b = robots(f"a{tag}"), robots(f"b{tag}")
    # Paper map: two robots in the obstacle band, heading into each other and the crowd.
    assert a.register(spawn=Pose(x=20.0, y=25.0, theta=0.0)).accepted
    assert b.register(spawn=Pose(x=23.0, y=25.2, theta=math.pi)).accepted
    trace = []
    for k in range(150):
        cmds = [(0.5, 0.3 * math.sin(k / 10)), (0.4, -0.2)] if k % 40 < 30 else [None, (0.0, 1.0)]
        states = step_all([a, b], cmds)
        for s in states:
            trace.append((s.step, s.robot[0], s.pose.x, s.pose.y, s.pose.theta, s.battery_pct, tuple(s.scan.ranges)))
    trace.extend((s.step, tuple((o.x, o.y) for o in s.obstacles)) for s in a.snapshots)
    a.close(), b.close()
    proc.terminate()
    proc.wait(5)
    return trace


def test_lockstep_same_seed_same_commands_identical_states(start_world, robots):
    one = _run_lockstep(start_world, robots, "1", "11")
    two = _run_lockstep(start_world, robots, "2", "11")
    assert len(one) > 300
    assert one == two
    other = _run_lockstep(start_world, robots, "3", "12")
    assert one != other, "another seed should place the obstacles elsewhere"


def test_lockstep_waits_for_every_participant(start_world, robots, router_endpoint, fleet):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=5.0, y=5.0)).accepted
    r.drive(0.2, 0.0, 3)
    station = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "station", "s1")
    try:
        station.subscribe(station.keys.key(keys.CLOCK, keys.WORLD_ID))
        station.declare_alive()  # a station's liveliness token makes it a participant
        time.sleep(0.3)
        held = r.step(0.2).step
        for _ in range(20):
            r.poll(0.01)
        assert r.clock.step == held, "the world must wait for the station's StepDone"
        station.publish(keys.STEP_DONE, StepDone(participant="s1", role="station", step=held))
        assert r.await_step().step == held + 1
        r.step(0.2)
        for _ in range(20):
            r.poll(0.01)
        assert r.clock.step == held + 1, "and again for the next step"
    finally:
        station.close()  # its token vanishes: the world stops waiting for it
    start = r.await_step().step
    assert r.drive(0.2, 0.0, 10).step >= start + 10


def test_lockstep_roll_call_lists_the_robots_and_nothing_runs_until_all_are_there(start_world, robots):
    start_world("--expect", "2")
    a, b = robots("a"), robots("b")
    assert a.register(spawn=Pose(x=5.0, y=5.0)).accepted
    a.wait(lambda: a.clock and a.clock.robots == ["a"], what="a clock listing a")
    assert not a.clock.running and a.clock.step == 0
    assert b.register(spawn=Pose(x=8.0, y=5.0)).accepted
    a.wait(lambda: a.clock.robots == ["a", "b"], what="a clock listing a and b")
    assert not a.clock.running, "one participant has not answered the roll call yet"
    step_all([a, b], [None, None])
    state = a.await_step()
    assert (a.clock.step, a.clock.running, a.clock.robots) == (1, True, ["a", "b"])
    assert state.step == 1
    b.close()  # its token vanishes: the world stops waiting for it and stops listing it
    a.wait(lambda: a.step(None) and a.clock.robots == ["a"], what="a clock without b")


@pytest.mark.parametrize(
    ("name", "size", "origin"), [("warehouse", (30.18, 50.22), (-15.1, -25.0)), ("depot", (30.2, 15.35), (0.0, 0.0))]
)
def test_ros_maps_load_with_the_right_extents(start_world, robots, name, size, origin):
    start_world("--obstacles", "2", map_=shared_maps() / f"{name}.yaml")
    r = robots("r1")
    grid = r.get_map()
    info = grid.info
    assert (info.width * info.resolution, info.height * info.resolution) == pytest.approx(size)
    assert (info.origin.x, info.origin.y) == pytest.approx(origin)
    assert len(grid.data) == info.width * info.height
    assert set(grid.data) <= {0, 100, 255}  # int8 cells: free, occupied, unknown (-1)
    reply = r.register()  # no stations in a ROS map: a random free point from the seeded RNG
    assert reply.accepted
    x, y = reply.spawn.x, reply.spawn.y
    assert origin[0] < x < origin[0] + size[0] and origin[1] < y < origin[1] + size[1]
    end = r.drive(0.3, 0.0, 20)
    assert end.odometer_m > 0.1 or end.collisions.wall > 0


def test_bad_commands_are_rejected_and_the_world_keeps_running(start_world, robots, router_endpoint, fleet):
    proc = start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=5.0, y=5.0), max_v=0.5).accepted
    ghost = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "robot", "ghost")
    try:
        r.await_step()
        r.command(0.2, 0.0)
        cmd_key = r.node.key(keys.CMD_VEL)
        bad = [
            encode(VelocityCommand(robot="r1", v=float("nan"), w=0.0)),
            encode(VelocityCommand(robot="r1", v=5.0, w=0.0)),
            encode(VelocityCommand(robot="r1", v=0.1, w=30.0)),
            b"\xc1not msgpack",
        ]
        for payload in bad:
            r.node.session.put(cmd_key, payload)
        ghost.publish(keys.CMD_VEL, VelocityCommand(robot="ghost", v=0.1, w=0.0))  # unknown robot
        ghost.publish(keys.CMD_VEL, VelocityCommand(robot="r1", v=0.5, w=0.0))  # commands another robot
        r.finish_step()
        end = r.drive(None, 0.0, 8)
        assert end.velocity.v == pytest.approx(0.2, abs=0.01), "only the valid command may act"
        rejected = [e for e in r.events if e.kind == "rejected"]
        details = " | ".join(e.detail for e in rejected)
        assert len(rejected) == 6, details
        for text in ("undecodable", "exceeds max_v", "exceeds max_w", "unknown robot 'ghost'", "may not command"):
            assert text in details
    finally:
        ghost.close()
    proc.terminate()
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0
    assert '"rejected_commands":6' in out
    metrics = r.wait(lambda: r.metrics, 5, "WorldMetrics")
    assert isinstance(metrics, WorldMetrics) and metrics.rejected_commands == 6
    assert metrics.robots["r1"]["commands"] == 1


def test_free_running_clock_follows_the_speed_factor(start_world, make_node):
    start_world("--speed", "10", lockstep=False)
    node = make_node("client", "watch")
    node.subscribe(node.keys.key(keys.CLOCK, keys.WORLD_ID))
    seen: list[tuple[float, float]] = []
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        node.inbox.wait(0.05)
        seen += [(time.monotonic(), e.msg.t) for e in node.inbox.drain() if isinstance(e, Envelope)]
    assert all(isinstance(e, float) for _, e in seen)
    (w0, t0), (w1, t1) = seen[0], seen[-1]
    rate = (t1 - t0) / (w1 - w0)
    assert 5.0 < rate < 11.0, f"simulated seconds per wall second: {rate:.2f}"
