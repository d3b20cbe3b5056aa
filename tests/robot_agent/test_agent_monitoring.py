"""What a real robot process tells monitors about itself: its planned path (on change) and its blackboard
(changes, throttled in simulated time), while it drives a task in a real lockstep world."""

from __future__ import annotations

import itertools
import math

import pytest

from protocol.messages import BidKind

pytestmark = pytest.mark.e2e


def _points(path) -> list[tuple[float, float]]:
    return list(zip(path.points[::2], path.points[1::2], strict=True))


def test_robot_publishes_its_path_on_change_and_its_blackboard(start_world, start_robot, station):
    start_world()
    s = station()
    start_robot("r1", "--spawn", "4,4,0")
    task = s.task((4.0, 4.0), (20.0, 4.0))
    assert s.assign(task, "r1").kind == BidKind.BID
    s.wait_completed(task.header.id, 60)
    s.wait(lambda: s.heard.paths and not s.heard.paths[-1].points, 10, "the path cleared after arriving")
    steps = s.clock.step
    paths = [p for p in s.heard.paths if p.robot == "r1"]
    # The plan to the goal goes around the 2 m x 4 m block in the hall: more than a straight segment.
    driven = [p for p in paths if p.goal is not None and math.dist((p.goal.x, p.goal.y), (20.0, 4.0)) < 1e-6]
    assert driven, [(p.seq, p.goal) for p in paths]
    route = _points(driven[0])
    assert len(route) >= 3 and math.dist(route[-1], (20.0, 4.0)) < 0.3
    assert math.dist(route[0], (4.0, 4.0)) < 1.0
    # Sent when the plan changes (and every 5 simulated s), never every step.
    assert len(paths) < steps / 10, (len(paths), steps)
    assert [p.seq for p in paths] == sorted(p.seq for p in paths)
    # The blackboard: a keyframe first, then changes, at most every 0.5 simulated s.
    boards = [b for b in s.heard.blackboards if b.robot == "r1"]
    assert boards[0].full and {"pose", "battery", "docked", "task", "goal"} <= set(boards[0].entries)
    assert all(b.t - a.t >= 0.5 - 1e-6 for a, b in itertools.pairwise(boards))
    assert any(b.entries.get("task") == task.header.id for b in boards)
    assert any(b.entries.get("goal") == [20.0, 4.0] for b in boards)
    assert any("CanContinue.FB" in b.entries for b in boards)
    moving = [b for b in boards if not b.full and "pose" in b.entries]
    assert moving and all(len(b.entries["pose"]) == 3 for b in moving)
    assert any(not b.full and "docked" not in b.entries for b in boards), "changes only between keyframes"
