"""Issue 20, the station's side, as a user meets it: a real ``btfleet station`` process, the ``btfleet tasks``
command line, robots stood in by bidders over real Zenoh.

A goal a robot cannot stop at is refused at intake; a task robots keep getting stuck on ends; a task nobody
can do is warned about, shows the robots' CANNOT answers and fails after its deadline, and ``tasks show`` is
a human view of the one done beside it; a second station with a live id is refused.
"""

from __future__ import annotations

import json
import subprocess
import threading

import pytest

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import HelpCall, HelpReason, Pose, TaskState
from protocol.transport import Envelope
from station.intake import parse_subtasks
from tests.conftest import btfleet_cmd, read_line_with
from tests.station.helpers import ProcessRig, records, story, submission, submit, wait_until
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map

pytestmark = pytest.mark.e2e


@pytest.fixture
def rig(router_endpoint, fleet, make_node, spawn, tmp_path):
    class Rig(ProcessRig):
        @staticmethod
        def station(*extra: str, bounds: str | None = "-20,-20,20,20"):
            where = ["--bounds", bounds] if bounds else []
            proc = spawn(
                btfleet_cmd("station", "--fleet", fleet, "--connect", router_endpoint, "--id", "s1", "--pose", "3,5",
                            "--db", str(tmp_path / "s1.db"), "--bid-window", "1", "--backoff-base", "0.5",
                            *where, *extra)
            )  # fmt: skip
            read_line_with(proc, "station s1 ready", timeout=20)
            return proc

    rig = Rig(router_endpoint, fleet, make_node, tmp_path / "s1.db")
    yield rig
    rig.close()


def _serve_map(node, grid, stop: threading.Event) -> threading.Thread:
    """Answer the station's map requests as the world does, from the world's own map code."""
    node.serve(keys.MAP)

    def loop():
        while not stop.is_set():
            node.inbox.wait(0.05)
            for e in node.inbox.drain():
                if isinstance(e, Envelope) and e.query is not None:
                    node.reply(e, grid)

    thread = threading.Thread(target=loop, daemon=True, name="test-map")
    thread.start()
    return thread


def test_a_goal_on_the_edge_of_a_block_is_refused_at_submit(rig, make_node):
    stop = threading.Event()
    _serve_map(make_node("world", WORLD_ID), to_occupancy_grid(load_map("paper")), stop)
    try:
        rig.station(bounds=None)
        wait_until(lambda: "map has not answered" not in submit(rig.client, "s1", submission((10, 5), (25, 20))).error,
                   10, "the station to learn the map")  # fmt: skip
        edge = rig.cli("tasks", "submit", "--start", "10,5", "--goal", "25,10")
        lines = edge.stderr.strip().splitlines()
        assert edge.returncode == 1 and len(lines) == 1 and "Traceback" not in edge.stderr, edge.stderr
        assert lines[0].startswith("error: station s1 refused the task: goal (25, 10) is blocked or unreachable")
        assert edge.stdout == ""
        off = rig.cli("tasks", "submit", "--start", "10,5", "--goal", "25,10.6")
        assert off.returncode == 0 and off.stdout.strip().startswith("s1-"), off.stderr
    finally:
        stop.set()


def test_a_task_robots_keep_getting_stuck_on_fails_after_three_calls(rig):
    rig.station()
    r1, r2 = rig.bidder("r1", 1.0, step_s=1e6), rig.bidder("r2", 2.0, step_s=1e6)  # never done: always stuck
    task = submit(rig.client, "s1", submission((1, 1), (6, 2))).task_id
    callers = []
    for seq in range(3):
        held = wait_until(lambda: (r := records(rig.client)[task]).state == TaskState.ASSIGNED and r, 20,
                          f"the task held again before stuck call {seq + 1}", lambda: story(rig.db))  # fmt: skip
        holder = {"r1": r1, "r2": r2}[held.robot]
        call = HelpCall(robot=holder.id, pose=Pose(x=1, y=1), reason=HelpReason.STUCK, text="could not move",
                        task_id=task, seq=seq)  # fmt: skip
        holder.node.publish(keys.HELP, call)
        callers.append(holder.id)
        if seq < 2:
            wait_until(lambda r=held.round: records(rig.client)[task].round > r, 20, "the task re-auctioned",
                       lambda: story(rig.db))  # fmt: skip
    end = wait_until(lambda: (r := records(rig.client)[task]).state == TaskState.FAILED and r, 20,
                     "the task failed after the third stuck call", lambda: story(rig.db))  # fmt: skip
    assert f"3 stuck help calls on the way to (1, 1) ({', '.join(callers)})" in end.reason, end.reason
    assert end.round == 3, "no fourth round"
    shown = rig.cli("tasks", "list")
    assert "failed" in shown.stdout and "3 stuck help calls" in shown.stdout


def test_a_task_nobody_can_do_is_warned_about_shows_why_and_fails_at_its_deadline(rig):
    rig.station("--unmet-deadline", "30")  # simulated: 6 s of the test clock
    early = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "5,5", "--requires", "warp_drive")
    assert early.returncode == 0 and early.stdout.strip() == "s1-0001", early.stderr
    assert (
        early.stderr.strip() == "warning: no robot is alive yet, so station s1 cannot tell whether one has warp_drive"
    )
    rig.bidder("r1", 1.0, capabilities=["lift"])
    wait_until(lambda: records(rig.client)["s1-0001"].answers, 10, "r1's answer to s1-0001")

    def submitted():  # until r1's RobotInfo has reached the station
        out = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "5,5", "--requires", "warp_drive")
        return out if "r1: lift" in out.stderr else None

    late = wait_until(submitted, 10, "a warning naming r1's capabilities")
    task = late.stdout.strip()
    assert late.returncode == 0 and task.startswith("s1-")
    assert late.stderr.strip() == "warning: no live robot has warp_drive (capabilities: r1: lift)"
    wait_until(lambda: records(rig.client)[task].answers, 10, f"r1's answer to {task}")
    listed = rig.cli("tasks", "list").stdout
    row = next(line for line in listed.splitlines() if line.startswith(task))
    assert "r1 CANNOT: unmet requirements: warp_drive" in row and "failed" not in row, listed
    body = parse_subtasks("goto:0,0;wait:1;goto:5,5")
    lift = submit(rig.client, "s1", submission(requirements=["lift"], body=body))
    assert lift.ok and lift.warning == "", "no warning for what a live robot can do"
    warp = ("s1-0001", task)
    failed = wait_until(lambda: (r := records(rig.client)) and all(r[t].state == TaskState.FAILED for t in warp) and r,
                        20, "both warp_drive tasks failed at their deadline", lambda: story(rig.db))  # fmt: skip
    why = failed[task].reason
    assert why.startswith("no live robot has warp_drive (capabilities: r1: lift) for 3") and "unmet-deadline 30" in why
    assert "last answers: r1 CANNOT: unmet requirements: warp_drive" in why
    done = wait_until(lambda: (r := records(rig.client)) and r[lift.task_id].state == TaskState.COMPLETED and r, 15,
                      "the lift task done by r1")  # fmt: skip
    assert [t for t, r in done.items() if r.state == TaskState.FAILED] == [t for t in done if t != lift.task_id]

    shown = rig.cli("tasks", "show", lift.task_id)  # the human view
    assert shown.returncode == 0, shown.stderr
    head, *rest = shown.stdout.splitlines()
    assert head.startswith(f"task {lift.task_id} of station s1: completed, round 1, holder r1, 100% done"), head
    assert "from (0, 0) to (5, 5), priority 0, requires lift" in rest[0]
    subs = [x.strip() for x in rest[rest.index("sub-tasks:") + 1 : rest.index("history:")]]
    assert subs == [
        "[x] 1. goto (0, 0) tolerance_m=0.3",
        "[x] 2. wait duration_s=1",
        "[x] 3. goto (5, 5) tolerance_m=0.3",
    ]
    history = rest[rest.index("history:") + 2 :]
    states = [h.split()[2] for h in history]
    assert states[:2] == ["queued", "auctioning"] and "assigned" in states and states[-1] == "completed", rest
    assert any(h.split()[1:4] == ["1", "assigned", "r1"] and "accepted round 1" in h for h in history), history
    raw = json.loads(rig.cli("tasks", "show", task, "--json").stdout)  # the station's record
    assert raw["state"] == "failed" and raw["task"]["header"]["requirements"] == ["warp_drive"]
    assert [e[1] for e in raw["history"]][-1] == "failed" and raw["answers"].startswith("r1 CANNOT")


def test_a_second_station_with_a_live_id_is_refused_and_creates_nothing(rig, tmp_path, fleet):
    rig.station()
    other = tmp_path / "other.db"
    second = subprocess.run(
        btfleet_cmd("station", "--fleet", fleet, "--connect", rig.endpoint, "--id", "s1", "--pose", "0,0",
                    "--db", str(other), "--bounds", "0,0,1,1"),
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 1 and "Traceback" not in second.stderr, second.stderr
    assert lines[-1].startswith(f"error: station id 's1' is taken: another live station process has it in fleet "
                                f"{fleet!r}")  # fmt: skip
    assert [x for x in lines if "error" in x.lower()] == lines[-1:], "one line says why"
    assert not other.exists(), "the refused station created its database"
    assert submit(rig.client, "s1", submission()).task_id == "s1-0001", "the first station goes on"
