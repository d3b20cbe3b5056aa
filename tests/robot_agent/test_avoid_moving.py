"""Tracking and velocity-obstacle avoidance against synthetic moving circles (unicycle kinematics, no world).

Every scenario is first driven blind (the scan sees nothing) to show that the circle would hit the robot,
then with the scan: no contact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.messages import Pose
from robot_agent.motion import MotionLimits, PathFollower, avoid, movers_in_robot_frame, scan_hits
from robot_agent.tracks import Tracker, clusters
from tests.robot_agent.moving import circle, meet, scan_of


def _track(tracker: Tracker, pose: Pose, circles, t: float):
    rays, points = scan_hits(scan_of(pose, circles))
    return tracker.update(pose, rays, points, 72, t)


def test_tracker_estimates_position_and_velocity_of_a_moving_circle():
    tracker, pose = Tracker(), Pose(x=1.0, y=1.0, theta=0.7)
    for k in range(20):
        t = k * 0.1
        _track(tracker, pose, [(3.0 + 0.5 * t, 2.0 - 0.3 * t, 0.3)], t)
    (tr,) = tracker.tracks
    assert tr.hits == 20 and tr.id == 0
    assert math.dist((tr.vx, tr.vy), (0.5, -0.3)) < 0.08
    assert math.dist((tr.x, tr.y), (3.0 + 0.5 * 1.9, 2.0 - 0.3 * 1.9)) < 0.1
    assert abs(tr.radius - 0.3) < 0.05


def test_tracker_keeps_two_things_apart_and_drops_what_is_gone():
    tracker, pose = Tracker(), Pose(x=0.0, y=0.0, theta=0.0)
    for k in range(10):
        t = k * 0.1
        _track(tracker, pose, [(2.0, -1.0 + 0.5 * t, 0.3), (-2.0, 1.0 - 0.5 * t, 0.3)], t)
    a, b = sorted(tracker.tracks, key=lambda tr: tr.x)
    assert (a.id, b.id) == (1, 0) or (a.id, b.id) == (0, 1)
    assert a.vy < -0.4 and b.vy > 0.4
    for k in range(10, 18):  # both gone from view
        _track(tracker, pose, [], k * 0.1)
    assert tracker.tracks == []


def test_clusters_join_across_the_scan_seam_and_leave_out_walls():
    pose = Pose(x=0.0, y=0.0, theta=0.0)
    rays, points = scan_hits(scan_of(pose, [(-2.0, 0.0, 0.3)]))  # straight behind: rays 0.. and ..71
    assert rays[0] == 0 and rays[-1] == 71
    (group,) = clusters(rays, points, 72)
    assert len(group) == len(rays)
    wall = np.column_stack((np.full(15, 1.0), np.linspace(-0.7, 0.7, 15)))
    assert clusters(np.arange(15), wall, 72) == []


def test_a_person_walking_at_a_standing_robot_makes_it_move_away():
    limits = MotionLimits()
    movers = np.asarray([[1.2, 0.0, -0.5, 0.0, 0.55]])  # 0.65 m surface gap, closing at 0.5 m/s
    v, w = avoid((0.0, 0.0), (0.0, 0.0), np.zeros((0, 2)), limits, 0.1, movers)
    assert v < 0 or abs(w) > 0.5  # backs off or turns to side-step, never stands
    side = np.asarray([[0.0, 1.2, 0.0, -0.5, 0.55]])  # from the left
    v, w = avoid((0.0, 0.0), (0.0, 0.0), np.zeros((0, 2)), limits, 0.1, side)
    assert abs(v) > 0.1


def test_movers_in_robot_frame_rotate_position_and_velocity():
    tracker = Tracker()
    pose = Pose(x=1.0, y=0.0, theta=math.pi / 2)
    for k in range(10):
        _track(tracker, pose, [(1.0 + 0.0 * k, 3.0 - 0.05 * k, 0.3)], k * 0.1)
    (row,) = movers_in_robot_frame(tracker.tracks, pose, 0.9, MotionLimits())
    assert row[0] == pytest.approx(2.55, abs=0.1) and abs(row[1]) < 0.1  # ahead of the robot
    assert row[2] == pytest.approx(-0.5, abs=0.1) and abs(row[3]) < 0.1  # coming at it


SCENARIOS = {
    # Crosses the path from the right at 0.5 m/s, reaching it when the robot does.
    "from the side": (MotionLimits(), [circle(3.0, -3.25, 0.0, 0.5)]),
    "from the side, later": (MotionLimits(), [circle(3.0, -3.75, 0.0, 0.5)]),
    "from the left": (MotionLimits(), [circle(4.0, 4.0, 0.0, -0.5)]),
    "head-on": (MotionLimits(), [circle(9.0, 0.0, -0.5, 0.0)]),
    # The robot is slower than the person walking up its path from behind.
    "from behind": (MotionLimits(max_v=0.3), [circle(-2.5, 0.0, 0.5, 0.0)]),
    "two crossing": (MotionLimits(), [circle(3.0, -3.25, 0.0, 0.5), circle(6.0, 3.0, 0.0, -0.5)]),
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_no_contact_with_circles_moving_across_its_way(name):
    limits, circles = SCENARIOS[name]
    start, path = Pose(x=0.0, y=0.0, theta=0.0), [(0.0, 0.0), (10.0, 0.0)]
    _, blind_gap, _ = meet(PathFollower(path, limits), start, circles, 20.0, see=False)
    assert blind_gap < 0.0, f"{name}: the circle would not touch a robot that does not avoid it ({blind_gap:.2f})"
    pose, gap, _ = meet(PathFollower(path, limits), start, circles, 60.0)
    assert gap > 0.0, f"{name}: closest surface gap {gap:.2f} m"
    assert pose.x > 9.0  # and it still gets where it was going
