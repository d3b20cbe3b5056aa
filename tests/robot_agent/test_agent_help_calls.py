"""Help calls from a robot that cannot do its work: boxed in by people, or nobody to take its task."""

from __future__ import annotations

import math

import pytest

from protocol.messages import BidKind, Drop, GoTo, HelpReason, Pick, TaskState
from tests.robot_agent.conftest import HALL

pytestmark = pytest.mark.e2e


def _ring(cx: float, cy: float, n: int = 6, r: float = 0.7) -> str:
    """Zones of one standing person each, in a ring round (cx, cy): gaps far narrower than a robot."""
    zones = []
    for k in range(n):
        x, y = cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)
        zones.append(f"{{ rect = [{x - 0.31:.3f}, {y - 0.31:.3f}, {x + 0.31:.3f}, {y + 0.31:.3f}], count = 1, "
                     "speed = 0.01, radius = 0.3, pause_s = 1000000 }")  # fmt: skip
    return "zones = [" + ", ".join(zones) + "]\n"


def test_a_boxed_in_robot_calls_for_help(start_world, start_robot, station, tmp_path):
    boxed = tmp_path / "boxed.toml"
    boxed.write_text(f'base = "{HALL}"\n' + _ring(5.0, 4.0))
    start_world(map_=boxed)
    s = station()
    start_robot("r1", "--spawn", "5,4,0")
    task = s.task((5.0, 4.0), (20.0, 4.0))
    s.assign(task, "r1")
    call = s.wait(lambda: next(iter(s.heard.helps), None), 90, "a help call")
    assert call.reason == HelpReason.STUCK and call.task_id == task.header.id, call
    assert math.dist((call.pose.x, call.pose.y), (5.0, 4.0)) < 0.5
    # It keeps calling (the recurrent signal) and stays put: there is no way out.
    s.wait(lambda: len(s.heard.helps) >= 3, 30, "three help calls")
    assert all(c.reason == HelpReason.STUCK for c in s.heard.helps[:3])


def test_a_transfer_nobody_can_take_is_a_help_call_and_retried(start_world, start_robot, station):
    start_world("--expect", "3")
    s = station()
    # As in test_agent_transfer.py, r1's small battery cannot finish (with room left to try twice); r2 could
    # drive there but cannot take a payload from another robot (no ``handover``), so it answers CANNOT.
    start_robot("r1", "--spawn", "4,4,0", "--battery-wh", "3.0", "--battery-pct", "6")
    start_robot("r2", "--spawn", "21.5,4.6,3.14")
    body = [GoTo(x=4.0, y=4.0), Pick(duration_s=1.0), GoTo(x=20.0, y=4.0), Drop(duration_s=1.0)]
    task = s.task((4.0, 4.0), (20.0, 4.0), body=body)
    s.assign(task, "r1")
    tid = task.header.id
    call = s.wait(lambda: next((h for h in s.heard.helps if h.reason == HelpReason.TRANSFER_FAILED), None), 120,
                  "a transfer_failed help call")  # fmt: skip
    assert call.robot == "r1" and call.task_id == tid
    # The call says which round failed and what each robot answered.
    assert call.text.startswith("transfer failed: round 2: r2 cannot") and "handover" in call.text, call.text
    first = next(a for _, a in s.heard.announces if a.task.id == tid and a.round == 2)
    assert "handover" in first.task.requirements
    # Nothing is lost: r1 keeps the task and tries again with a new round after retry_s.
    s.wait(lambda: any(a.task.id == tid and a.round >= 3 for _, a in s.heard.announces), 60, "a retried round")
    assert s.completed(tid) is None
    assert [i for i in s.heard.infos if i.robot == "r1"][-1].committed_task == tid


def test_a_robot_does_not_bid_again_for_a_task_it_gave_up_until_it_recharged(start_world, start_robot, station):
    """Bidding uses the last task's speed, CanContinue the cruising speed: near the margin a robot could win
    back the task it just gave up and give it up again, round after round (seen: 2386 rounds)."""
    start_world("--expect", "2")
    s = station()
    start_robot("r1", "--spawn", "4,4,0", "--battery-wh", "1.0", "--battery-pct", "8")
    body = [GoTo(x=4.0, y=4.0), Pick(duration_s=1.0), GoTo(x=20.0, y=4.0), Drop(duration_s=1.0)]
    task = s.task((4.0, 4.0), (20.0, 4.0), body=body)
    s.assign(task, "r1")
    tid = task.header.id
    s.wait(lambda: any(a.task.id == tid and a.round == 2 for _, a in s.heard.announces), 90, "r1's transfer round")
    s._status(tid, TaskState.QUEUED, None, 2)  # the owner takes it back, as on a failed transfer's help call
    s.wait(lambda: [i for i in s.heard.infos if i.robot == "r1"][-1].committed_task is None, 20, "r1 free")
    again = s.wait_bid(s.announce(task, round_=3), "r1")
    assert again.kind == BidKind.CANNOT and f"gave {tid} up" in again.reason, again
