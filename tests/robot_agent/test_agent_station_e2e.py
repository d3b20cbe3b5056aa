"""End to end with real processes only: world, station, two robots. Tasks are submitted to the station,
auctioned, executed and completed; the robots reserve the station's docks to recharge."""

from __future__ import annotations

import time

import pytest

from protocol import keys
from protocol.messages import DockRequest, Point, SubmitReply, TaskList, TaskQuery, TaskState, TaskSubmission
from tests.conftest import btfleet_cmd, read_line_with

pytestmark = pytest.mark.e2e


def _ask(node, topic, request, timeout=30.0, ok=lambda a: True):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        answers = [a for a in node.query(topic, "s1", request, timeout=2.0) if ok(a)]
        if answers:
            return answers[0]
        time.sleep(0.1)
    raise AssertionError(f"station never answered {topic.name} as wanted")


def test_station_auctions_two_tasks_to_two_robots(start_world, start_robot, spawn, router_endpoint, fleet,
                                                    tmp_path, make_node):  # fmt: skip
    start_world("--expect", "3")  # step 0 waits for the station and both robots
    station = spawn(btfleet_cmd("station", "--fleet", fleet, "--connect", router_endpoint, "--id", "s1", "--pose",
                                "1,4,0", "--docks", "2", "--db", str(tmp_path / "s1.db")))  # fmt: skip
    read_line_with(station, "station s1 ready", timeout=30)
    start_robot("r1", "--spawn", "5,2,0")
    start_robot("r2", "--spawn", "20,6,3.14")
    client = make_node("client", "c1")
    dock_requests: list[DockRequest] = []
    client.subscribe(client.keys.any_speaker(keys.DOCK_REQUEST, subject="s1"))
    ids = []
    for start, goal in (((6.0, 6.0), (9.0, 6.0)), ((19.0, 2.0), (15.0, 2.0))):
        sub = TaskSubmission(start=Point(x=start[0], y=start[1]), goal=Point(x=goal[0], y=goal[1]))
        reply = _ask(client, keys.SUBMIT, sub, ok=lambda a: isinstance(a, SubmitReply) and a.ok)
        ids.append(reply.task_id)

    def states():
        got = _ask(client, keys.TASKS, TaskQuery(), ok=lambda a: isinstance(a, TaskList))
        return {r.task.header.id: r for r in got.tasks}

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        records = states()
        if all(records.get(i) and records[i].state == TaskState.COMPLETED for i in ids):
            break
        time.sleep(0.3)
    else:
        pytest.fail(f"tasks not completed: {[(i, records.get(i) and records[i].state) for i in ids]}")
    holders = {records[i].robot for i in ids}
    # Each went to the robot nearer to it: r1 is by the first task, r2 by the second.
    assert [records[i].robot for i in ids] == ["r1", "r2"], holders
    assert all(all(s.done for s in records[i].task.body) for i in ids)
    for item in client.inbox.drain():
        dock_requests.append(item.msg)
    assert {d.robot for d in dock_requests} == {"r1", "r2"}, "both robots asked the station for a dock"


def test_a_committed_robot_queues_the_next_task_and_starts_it_when_done(
    start_world, start_robot, spawn, router_endpoint, fleet, tmp_path, make_node
):
    start_world("--expect", "2")
    station = spawn(btfleet_cmd("station", "--fleet", fleet, "--connect", router_endpoint, "--id", "s1", "--pose",
                                "1,4,0", "--docks", "1", "--db", str(tmp_path / "s1.db")))  # fmt: skip
    read_line_with(station, "station s1 ready", timeout=30)
    start_robot("r1", "--spawn", "5,2,0")
    client = make_node("client", "c1")
    client.subscribe(client.keys.any_speaker(keys.ROBOT_INFO))
    ids = []
    for start, goal in (((6.0, 6.0), (9.0, 6.0)), ((10.0, 2.0), (14.0, 2.0))):
        sub = TaskSubmission(start=Point(x=start[0], y=start[1]), goal=Point(x=goal[0], y=goal[1]))
        ids.append(_ask(client, keys.SUBMIT, sub, ok=lambda a: isinstance(a, SubmitReply) and a.ok).task_id)
    infos = []
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        infos += [i.msg for i in client.inbox.drain() if hasattr(i, "msg")]
        got = _ask(client, keys.TASKS, TaskQuery(), ok=lambda a: isinstance(a, TaskList))
        records = {r.task.header.id: r for r in got.tasks}
        if all(records.get(i) and records[i].state == TaskState.COMPLETED for i in ids):
            break
        time.sleep(0.3)
    else:
        pytest.fail(f"tasks not completed: {[(i, records.get(i) and records[i].state) for i in ids]}")
    assert [records[i].robot for i in ids] == ["r1", "r1"]
    both = [(i.committed_task, i.queued_task) for i in infos if i.robot == "r1" and i.queued_task]
    assert both, "r1 never reported a queued task while committed"
    assert {c for c, _ in both} <= set(ids) and {q for _, q in both} <= set(ids) and all(c != q for c, q in both)
    # the queued one starts at once: r1 never reports being free between the two tasks
    seq = [i.committed_task for i in infos if i.robot == "r1"]
    first, second = seq.index(both[0][0]), len(seq) - 1 - seq[::-1].index(both[0][1])
    assert None not in seq[first : second + 1], seq
