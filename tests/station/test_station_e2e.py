"""Real station processes (``btfleet station``), real bidder processes, kill -9 and restarts, the CLI."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest

from protocol import keys
from protocol.lease import LEASE_S, REAUCTION_MARGIN_S
from protocol.messages import HelpCall, HelpReason, Pose, TaskState, TaskStatus
from protocol.transport import Envelope
from station.store import read_events
from tests.conftest import btfleet_cmd, read_line_with
from tests.station.helpers import ProcessRig, records, story, submission, submit, wait_until

#: A silent holder's tasks wait this long (simulated) before they are re-auctioned.
SILENCE = LEASE_S + REAUCTION_MARGIN_S

pytestmark = pytest.mark.e2e


@pytest.fixture
def rig(router_endpoint, fleet, make_node, spawn, tmp_path):
    """A test clock, a client, station processes, bidder processes and in-process bidders."""

    class Rig(ProcessRig):
        @staticmethod
        def station(*extra: str, id_: str = "s1"):
            proc = spawn(
                btfleet_cmd(
                    "station", "--fleet", fleet, "--connect", router_endpoint, "--id", id_, "--pose", "0,0",
                    "--docks", "2", "--db", str(tmp_path / f"{id_}.db"), "--bounds", "-20,-20,20,20",
                    "--bid-window", "1", "--award-retry", "0.25", "--backoff-base", "0.5", *extra,
                )
            )  # fmt: skip
            read_line_with(proc, f"station {id_} ready", timeout=20)
            return proc

        @staticmethod
        def bidder_process(robot: str, value: float, step: float, *extra: str):
            cmd = [sys.executable, "-m", "tests.station.peers.bidder", fleet, router_endpoint, robot]
            proc = spawn([*cmd, "--value", str(value), "--step", str(step), *extra])
            read_line_with(proc, f"bidder {robot} ready", timeout=20)
            return proc

    rig = Rig(router_endpoint, fleet, make_node, tmp_path / "s1.db")
    yield rig
    rig.close()


def _status_spy(rig):
    """Wall-clock arrival times of every TaskStatus the station publishes."""
    spy = rig.client
    spy.subscribe(spy.keys.any_speaker(keys.TASK_STATUS, role="station"))
    seen: list[tuple[float, TaskStatus]] = []

    def poll():
        now = time.monotonic()
        seen.extend((now, e.msg) for e in spy.inbox.drain() if isinstance(e, Envelope))
        return seen

    return poll


def test_robot_killed_mid_task_is_reauctioned_and_finished(rig):
    rig.station()
    r1 = rig.bidder_process("r1", 1.0, 1.0)
    r2 = rig.bidder("r2", 5.0, step_s=0.1)
    poll = _status_spy(rig)
    body = "goto:1,1;goto:2,2;goto:3,3;goto:4,4"
    sub = submission(body=__import__("station.intake", fromlist=["x"]).parse_subtasks(body))
    assert submit(rig.client, "s1", sub).task_id == "s1-0001"
    read_line_with(r1, "done s1-0001 1", timeout=20)
    wait_until(lambda: records(rig.client)["s1-0001"].progress > 0, 10, "the station hearing of r1's progress")
    killed, killed_t = time.monotonic(), rig.publisher.t
    r1.send_signal(signal.SIGKILL)
    done = wait_until(lambda: (r := records(rig.client)) and r["s1-0001"].state == TaskState.COMPLETED and r, 20,
                      "the task finished by r2")  # fmt: skip
    rec = done["s1-0001"]
    assert (rec.robot, rec.round) == ("r2", 2) and r2.accepted == ["s1-0001/r2"]
    assert [s.done for s in rec.task.body] == [True] * 4
    assert (rec.task.header.start.x, rec.task.header.start.y) == (1, 1), "the rest starts at the last done goto"
    # kill -9 is seen at once (liveliness), but the task waits for the lease and margin since r1's last word
    # (it reported every simulated second): a robot cut off by a partition could still be driving
    lost = [(t, s) for t, s in poll() if "r1 liveliness lost" in s.reason]
    assert lost, "the station re-auctioned r1's task when its token went"
    wait = lost[0][1].t - killed_t
    assert SILENCE - 1.5 <= wait <= SILENCE + 1.0, f"re-auctioned {wait:.2f} s after"
    assert lost[0][0] - killed < SILENCE, "within the wait in wall time too (the clock runs 5x)"


def test_hung_robot_is_seen_within_its_lease(rig):
    rig.station()
    r1 = rig.bidder_process("r1", 1.0, 5.0, "--lease-ms", "1000")
    rig.bidder("r2", 5.0, step_s=0.1)
    poll = _status_spy(rig)
    submit(rig.client, "s1", submission())
    read_line_with(r1, "accepted s1-0001/r1", timeout=20)
    wait_until(lambda: records(rig.client)["s1-0001"].robot == "r1", 10, "the station hearing r1's acceptance")
    hung = time.monotonic()
    r1.send_signal(signal.SIGSTOP)
    try:
        wait_until(lambda: any("r1 liveliness lost" in s.reason for _, s in poll()), 10, "the hung robot's loss")
        lost = next(t for t, s in poll() if "r1 liveliness lost" in s.reason) - hung
        assert 0.5 < lost < 3.0, f"a hung robot with a 1 s lease was seen after {lost:.2f} s"
        wait_until(lambda: records(rig.client)["s1-0001"].state == TaskState.COMPLETED, 20, "r2 finishing")
    finally:
        r1.send_signal(signal.SIGCONT)


def test_station_killed_and_restarted_loses_nothing_and_assigns_nothing_twice(rig):
    station = rig.station()
    bidders = [rig.bidder(f"r{i}", float(i), step_s=0.4) for i in range(1, 4)]
    ids = [submit(rig.client, "s1", submission(goal=(i, 2))).task_id for i in range(6)]
    assert ids == [f"s1-{n:04d}" for n in range(1, 7)]
    wait_until(lambda: sum(len(b.accepted) for b in bidders) >= 3, 20, "three tasks under way")
    station.send_signal(signal.SIGKILL)
    station.wait(5)
    time.sleep(0.5)  # robots keep working and reporting while the station is down
    rig.station()
    done = wait_until(
        lambda: (r := records(rig.client)) and len(r) == 6 and all(x.state == TaskState.COMPLETED for x in r.values())
        and r, 40, "all six tasks completed after the restart",
        lambda: story(rig.db) + f"\n{[(b.id, b.accepted, b.completed, b.dropped, b.holding) for b in bidders]}",
    )  # fmt: skip
    assert sorted(done) == ids
    completers = Counter(t for b in bidders for t in b.completed)
    twice = [t for t, n in completers.items() if n > 1]
    who = {b.id: (b.accepted, b.completed, b.dropped) for b in bidders}
    assert sorted(completers) == ids and not twice, f"done twice: {twice}\n{story(rig.db, twice)}\n{who}"
    accepts = Counter(a.split("/")[0] for b in bidders for a in b.accepted)
    assert accepts == Counter(ids), f"a task was accepted twice: {accepts}"
    assert submit(rig.client, "s1", submission()).task_id == "s1-0007", "the id counter survived"
    events = read_events(rig.db)
    assert sum(e.state == "completed" for e in events) == 6


def test_cli_submit_list_show_help_and_audit(rig, make_node):
    rig.station()
    ok = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "5,5", "--requires", "lift", "--priority", "3")
    assert ok.returncode == 0 and ok.stdout.strip() == "s1-0001", ok.stderr
    bad_goal = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "99,0")
    assert bad_goal.returncode == 1 and "goal (99, 0) is outside the map" in bad_goal.stderr
    bad_cap = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "1,1", "--requires", "Lift!")
    assert bad_cap.returncode == 1 and "capability 'Lift!' is not valid" in bad_cap.stderr
    bad_body = rig.cli("tasks", "submit", "--start", "0,0", "--goal", "1,1", "--subtasks", "fly:3")
    assert bad_body.returncode == 1 and "unknown kind 'fly'" in bad_body.stderr
    listing = rig.cli("tasks", "list")
    assert listing.returncode == 0 and "s1-0001" in listing.stdout and "s1-0002" not in listing.stdout
    shown = rig.cli("tasks", "show", "s1-0001", "--json")
    assert shown.returncode == 0 and '"requirements": [\n        "lift"' in shown.stdout, shown.stdout
    human = rig.cli("tasks", "show", "s1-0001").stdout
    assert human.startswith("task s1-0001 of station s1: queued") and "requires lift" in human, human
    robot = make_node("robot", "r7")
    call = HelpCall(robot="r7", pose=Pose(x=3.5, y=-1), reason=HelpReason.BATTERY, text="empty")
    wait_until(lambda: robot.publish(keys.HELP, call) or "r7" in rig.cli("help", "list").stdout, 20, "the help call")
    helps = rig.cli("help", "list")
    assert "battery" in helps.stdout and "(3.50, -1.00)" in helps.stdout
    audit = subprocess.run(btfleet_cmd("tasks", "audit", "--db", str(rig.db)), capture_output=True, text=True)
    assert audit.returncode == 0 and "s1-0001" in audit.stdout and "submitted" in audit.stdout


def test_station_refuses_a_database_of_another_station(rig, spawn, fleet):
    rig.station()
    proc = spawn(
        btfleet_cmd("station", "--fleet", fleet, "--connect", rig.endpoint, "--id", "s9", "--pose", "0,0",
                    "--db", str(rig.db), "--bounds", "0,0,1,1")
    )  # fmt: skip
    assert proc.wait(20) == 1
    assert "belongs to station 's1', not 's9'" in proc.stderr.read()


def test_tasks_file_is_submitted_once_across_restarts(rig, tmp_path):
    path = tmp_path / "tasks.toml"
    path.write_text(
        "[[task]]\nstart = [0, 0]\ngoal = [3, 3]\npriority = 2\n\n[[task]]\nstart = [1, 1]\ngoal = [2, 2]\n"
    )
    first = rig.station("--tasks", str(path))
    assert sorted(records(rig.client)) == ["s1-0001", "s1-0002"]
    first.send_signal(signal.SIGKILL)
    first.wait(5)
    rig.station("--tasks", str(path))
    assert sorted(records(rig.client)) == ["s1-0001", "s1-0002"]
    path.write_text("[[task]]\nstart = [0, 0]\n")
    out = subprocess.run(
        btfleet_cmd("station", "--id", "s3", "--pose", "0,0", "--tasks", str(path), "--db", str(tmp_path / "x.db")),
        capture_output=True,
        text=True,
        timeout=30,
        env={**os.environ, "BTFLEET_CONNECT": rig.endpoint},
    )
    assert out.returncode == 1 and "task 0: needs start and goal" in out.stderr
