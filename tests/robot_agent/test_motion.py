"""Path following and avoidance, simulated with unicycle kinematics (no world needed for the math)."""

from __future__ import annotations

import math

from protocol.messages import Pose, RangeScan
from robot_agent.motion import MotionLimits, PathFollower, avoid, min_clearance, pure_pursuit, scan_points, wrap


def _drive(follower: PathFollower, pose: Pose, scan_for, steps: int, dt: float = 0.1):
    v = w = 0.0
    t = 0.0
    for _ in range(steps):
        result = follower.step(pose, (v, w), scan_for(pose), t, dt)
        if result.arrived:
            return pose, t, True
        v, w = result.v, result.w
        theta = pose.theta + w * dt
        pose = Pose(x=pose.x + v * math.cos(theta) * dt, y=pose.y + v * math.sin(theta) * dt, theta=wrap(theta))
        t += dt
    return pose, t, False


def _no_scan(_pose):
    return RangeScan(angle_min=-math.pi, angle_increment=math.pi / 18, range_max=5.0, ranges=[5.0] * 36)


def test_wrap():
    assert math.isclose(wrap(3 * math.pi), math.pi) and math.isclose(wrap(-0.5), -0.5)


def test_pure_pursuit_turns_in_place_when_facing_away():
    v, w = pure_pursuit(Pose(x=0, y=0, theta=0), (-1.0, 0.1), MotionLimits())
    assert v == 0.0 and w > 0


def test_follows_an_l_shaped_path_to_the_goal():
    follower = PathFollower([(0.0, 0.0), (3.0, 0.0), (3.0, 3.0)])
    pose, t, arrived = _drive(follower, Pose(x=0, y=0, theta=0), _no_scan, 400)
    assert arrived and math.dist((pose.x, pose.y), (3, 3)) <= 0.3
    assert t < 6 / 0.5 * 2.5  # about the time the path takes at max speed, with turning


def test_scan_points_ignore_max_range_rays():
    scan = RangeScan(angle_min=0.0, angle_increment=math.pi / 2, range_max=5.0, ranges=[1.0, 5.0, 2.0])
    pts = scan_points(scan)
    assert pts.shape == (2, 2) and math.isclose(pts[0][0], 1.0) and math.isclose(pts[1][0], -2.0, abs_tol=1e-9)


def test_avoid_keeps_wish_when_clear_and_swerves_or_stops_when_blocked():
    limits = MotionLimits()
    clear = scan_points(RangeScan(angle_min=0, angle_increment=0.1, range_max=5, ranges=[5.0]))
    assert avoid((0.5, 0.0), (0.5, 0.0), clear, limits, 0.1) == (0.5, 0.0)
    wall_ahead = scan_points(RangeScan(angle_min=-0.05, angle_increment=0.05, range_max=5, ranges=[0.6, 0.5, 0.6]))
    v, w = avoid((0.5, 0.0), (0.5, 0.0), wall_ahead, limits, 0.1)
    assert min_clearance(wall_ahead, v, w, limits.horizon_s) > limits.radius + limits.clearance or v == 0.0
    assert (v, w) != (0.5, 0.0)


def test_passes_a_person_standing_on_the_path():
    person = (2.0, 0.0)

    def scan_for(pose: Pose) -> RangeScan:
        ranges = []
        n = 72
        for i in range(n):
            a = pose.theta - math.pi + i * 2 * math.pi / n
            # ray-circle intersection with the person (radius 0.3)
            dx, dy = math.cos(a), math.sin(a)
            fx, fy = pose.x - person[0], pose.y - person[1]
            b = fx * dx + fy * dy
            c = fx * fx + fy * fy - 0.3**2
            disc = b * b - c
            r = -b - math.sqrt(disc) if disc >= 0 and -b - math.sqrt(disc) > 0 else 5.0
            ranges.append(min(r, 5.0))
        return RangeScan(angle_min=-math.pi, angle_increment=2 * math.pi / n, range_max=5.0, ranges=ranges)

    follower = PathFollower([(0.0, 0.0), (4.0, 0.0)])
    pose, _, arrived = _drive(follower, Pose(x=0, y=0, theta=0), scan_for, 600)
    assert pose.x > 3.5
    assert arrived


def test_stuck_robot_backs_off_then_asks_for_replan():
    limits = MotionLimits(stuck_after_s=2.0, backoff_s=1.0)
    follower = PathFollower([(0.0, 0.0), (5.0, 0.0)], limits)
    pose = Pose(x=0, y=0, theta=0)
    results = [follower.step(pose, (0, 0), _no_scan(pose), t / 10, 0.1) for t in range(60)]
    assert any(r.v < 0 for r in results)  # backing off
    assert any(r.replan for r in results)
