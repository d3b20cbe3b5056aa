"""A real world process driven over Zenoh: unicycle kinematics, walls, stale commands, scans."""

from __future__ import annotations

import math

import pytest

from protocol.messages import Pose

pytestmark = pytest.mark.e2e


def test_straight_motion_matches_unicycle(start_world, robots):
    start_world()
    r = robots("r1")
    reply = r.register(spawn=Pose(x=5.0, y=2.0, theta=0.0), max_acc=10.0)
    assert reply.accepted and reply.spawn == Pose(x=5.0, y=2.0, theta=0.0)
    first = r.await_step()
    end = r.drive(0.4, 0.0, 100)  # 5 simulated seconds
    assert end.stamp - first.stamp == pytest.approx(5.0)
    assert end.pose.x == pytest.approx(5.0 + 0.4 * 5.0, abs=0.03)
    assert end.pose.y == pytest.approx(2.0, abs=0.005)
    assert end.pose.theta == pytest.approx(0.0, abs=0.005)
    assert end.velocity.v == pytest.approx(0.4, abs=0.005)
    assert end.odometer_m == pytest.approx(2.0, abs=0.03)


def test_turning_motion_matches_unicycle(start_world, robots):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=8.0, y=3.0, theta=0.5), max_acc=10.0).accepted
    v, w, steps = 0.3, 0.6, 80  # 4 s on a circle of radius 0.5 m
    r.await_step()
    end = r.drive(v, w, steps)
    radius, th0, th = v / w, 0.5, 0.5 + w * steps * 0.05
    x = 8.0 + radius * (math.sin(th) - math.sin(th0))
    y = 3.0 - radius * (math.cos(th) - math.cos(th0))
    assert end.pose.x == pytest.approx(x, abs=0.03)
    assert end.pose.y == pytest.approx(y, abs=0.03)
    assert math.remainder(end.pose.theta - th, math.tau) == pytest.approx(0.0, abs=0.03)
    assert end.velocity.w == pytest.approx(w, abs=0.01)


def test_driving_into_a_wall_stops_with_little_penetration(start_world, robots):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=13.5, y=5.0, theta=0.0), max_v=0.5).accepted
    r.await_step()
    deepest = 0.0
    for _ in range(120):  # 6 s at full speed toward the wall face at x = 15
        state = r.step(0.5, 0.0)
        deepest = max(deepest, state.pose.x + 0.25 - 15.0)
    end = r.await_step()
    assert end.pose.x > 14.7, "the robot never reached the wall"
    assert deepest < 0.02, f"penetrated {deepest * 100:.1f} cm into the wall"
    assert abs(end.velocity.v) < 0.02
    assert end.collisions.wall == 1
    assert any(e.kind == "collision" and e.robot == "r1" and e.other == "wall" for e in r.events)


def test_stale_command_brakes_to_a_stop(start_world, robots):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=5.0, y=5.0, theta=0.0), max_acc=2.0).accepted
    r.await_step()
    moving = r.drive(0.4, 0.0, 40)
    assert moving.velocity.v == pytest.approx(0.4, abs=0.01)
    coasting = r.drive(None, 0.0, 8)  # 0.4 s without commands: still inside the 0.5 s timeout
    assert coasting.velocity.v == pytest.approx(0.4, abs=0.01)
    stopped = r.drive(None, 0.0, 20)  # then it brakes at max_acc
    assert abs(stopped.velocity.v) < 1e-3
    assert stopped.pose.x == pytest.approx(r.drive(None, 0.0, 5).pose.x, abs=1e-4)


def test_scan_sees_the_wall_at_the_right_range(start_world, robots):
    start_world()
    r = robots("r1")
    assert r.register(spawn=Pose(x=12.0, y=3.0, theta=0.0)).accepted
    scan = r.await_step().scan
    assert len(scan.ranges) == 180 and scan.range_max == 5.0

    def ray(angle: float) -> float:
        return scan.ranges[round((angle - scan.angle_min) / scan.angle_increment) % len(scan.ranges)]

    assert ray(0.0) == pytest.approx(3.0, abs=0.01)  # the wall face at x = 15
    assert ray(-math.pi / 2) == pytest.approx(3.0, abs=0.01)  # the map's bottom edge
    assert ray(math.pi / 2) == 5.0  # 7 m to the top edge: beyond range
    a44 = math.radians(44.0)  # a ray angle of this 2-degree scan
    assert ray(a44) == pytest.approx(3.0 / math.cos(a44), abs=0.01)
    assert min(scan.ranges) >= 2.99, "the robot's own shape must not show in its scan"
