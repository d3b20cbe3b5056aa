"""FleetState: what the dashboard folds out of the fleet's messages (no network, no browser)."""

from __future__ import annotations

import json

from fleet.dashboard.state import HISTORY_PERIOD, FleetState
from protocol.keys import Keys
from protocol.messages import (
    Award,
    Bid,
    BtBlackboard,
    BtStatus,
    Clock,
    Evaluation,
    HelpCall,
    HelpList,
    HelpRecord,
    NodeStatus,
    PlannedPath,
    Point,
    Pose,
    RobotInfo,
    RobotState,
    TaskProgress,
    TaskStatus,
    WorldEvent,
)
from protocol.transport import Envelope, LivelinessChange

KEYS = Keys("f")


def env(msg, role: str, speaker: str) -> Envelope:
    from protocol import keys

    topic = {
        RobotState: keys.ROBOT_STATE,
        Clock: keys.CLOCK,
        BtStatus: keys.BT_STATUS,
        TaskStatus: keys.TASK_STATUS,
        TaskProgress: keys.PROGRESS,
        HelpCall: keys.HELP,
        Bid: keys.BID,
        Award: keys.AWARD,
        RobotInfo: keys.ROBOT_INFO,
        WorldEvent: keys.WORLD_EVENT,
        PlannedPath: keys.PATH,
        BtBlackboard: keys.BT_BLACKBOARD,
    }[type(msg)]
    subject = "x" if topic.subject else None
    key = KEYS.key(topic, speaker, subject, role)
    return Envelope(key, KEYS.parse(key), msg)


def state_of(robot: str, t: float, x: float = 1.0, battery: float = 80.0) -> RobotState:
    return RobotState(robot=robot, pose=Pose(x=x, y=2.0, theta=0.5), battery_pct=battery, stamp=t, odometer_m=x)


def test_robot_states_fill_the_world_and_the_table_and_versions_rise():
    s = FleetState("f")
    before = dict(s.versions)
    s.apply(env(state_of("r1", 1.0, x=3.0), "world", "main"))
    assert s.versions["world"] > before["world"] and s.versions["robots"] > before["robots"]
    world = json.loads(s.section_json("world"))
    assert world["robots"]["r1"]["x"] == 3.0 and world["robots"]["r1"]["battery"] == 80.0
    row = json.loads(s.section_json("robots"))["r1"]
    assert row["state"] == "idle" and row["distance"] == 3.0
    # built once per version: the same text object until something changes
    assert s.section_json("world") is s.section_json("world")
    s.apply(LivelinessChange("k", "robot", "r1", False))
    assert json.loads(s.section_json("robots"))["r1"]["state"] == "offline"


def test_history_keeps_one_frame_per_period_for_the_slider():
    s = FleetState("f")
    for step in range(100):  # 5 s at 50 ms
        s.apply(env(state_of("r1", step * 0.05, x=step * 0.01), "world", "main"))
    frames = s.history_since()
    assert len(frames) == int(5.0 / HISTORY_PERIOD)
    assert frames[0]["robots"][0][1] == 0.0 and frames[-1]["t"] >= 4.5
    assert [f["t"] for f in s.history_since(1.0, 2.0)] == [1.0, 1.5, 2.0]


def test_task_life_cycle_with_predicted_and_actual_and_the_prediction_error():
    s = FleetState("f")
    bid = Bid(
        auction_id="s1-0001",
        round=0,
        robot="r1",
        value=6.0,
        evaluations=[Evaluation(dT=1, dB=1), Evaluation(dT=2.0, dB=3.0), Evaluation(dT=1, dB=1)],
        pose=Pose(x=0, y=0),
        battery_pct=90,
    )
    s.apply(env(bid, "robot", "r1"))
    s.apply(env(Award(auction_id="s1-0001", round=0, task_id="s1-0001", robot="r1", auctioneer="s1"), "station", "s1"))
    task = s.full()["tasks"]["s1-0001"]
    assert (task["robot"], task["dT_pred"], task["dB_pred"]) == ("r1", 2.0, 3.0)
    s.apply(env(TaskStatus(task_id="s1-0001", state="underway", station="s1", robot="r1", t=5), "station", "s1"))
    assert s.full()["robots"]["r1"]["task"] == "s1-0001"
    done = TaskProgress(task_id="s1-0001", robot="r1", state="completed", dT_actual_min=2.5, dB_actual_pct=2.0, t=9)
    s.apply(env(done, "robot", "r1"))
    s.apply(env(TaskStatus(task_id="s1-0001", state="completed", station="s1", robot="r1", t=9), "station", "s1"))
    full = s.full()
    task = full["tasks"]["s1-0001"]
    assert (task["state"], task["dT_actual"], task["dB_actual"]) == ("completed", 2.5, 2.0)
    assert full["robots"]["r1"]["task"] is None and full["robots"]["r1"]["last_bid"] == 6.0
    assert full["meta"]["prediction_errors"]["r1"] == [[9.0, 0.5, -1.0]]
    # a late robot report does not roll the station's record back; a transfer round is the same task
    s.apply(env(TaskStatus(task_id="s1-0001", state="underway", station="s1", robot="r1", t=8), "robot", "r1"))
    s.apply(env(TaskStatus(task_id="s1-0002/r1", state="transferring", station="s1", t=3), "station", "s1"))
    assert s.full()["tasks"]["s1-0001"]["state"] == "completed"
    assert s.full()["tasks"]["s1-0002"]["state"] == "transferring"


def test_bt_statuses_accumulate_changes_and_keyframes_reset_them():
    s = FleetState("f")
    R, S, F, IDLE = NodeStatus.RUNNING, NodeStatus.SUCCESS, NodeStatus.FAILURE, NodeStatus.IDLE
    s.apply(env(BtStatus(robot="r1", tick=1, t=0.1, root=R, changes=[(0, R), (1, S), (2, R)]), "robot", "r1"))
    s.apply(env(BtStatus(robot="r1", tick=2, t=0.2, root=R, changes=[(1, F), (2, IDLE), (3, R)]), "robot", "r1"))
    bt = s.full()["bt"]["r1"]
    assert bt["statuses"] == {"0": 1, "1": 3, "3": 1} and bt["tick"] == 2 and bt["partial"] is False
    # a dashboard that joins mid-run knows only the changes until the robot's next keyframe
    late = FleetState("f")
    late.apply(env(BtStatus(robot="r1", tick=7, t=0.7, root=R, changes=[(3, S)]), "robot", "r1"))
    assert late.full()["bt"]["r1"]["partial"] is True
    late.apply(env(BtStatus(robot="r1", tick=50, t=5, root=S, changes=[(0, S), (4, S)], full=True), "robot", "r1"))
    bt = late.full()["bt"]["r1"]
    assert bt["statuses"] == {"0": 2, "4": 2} and bt["partial"] is False


def test_help_calls_and_alerts_with_positions_and_resolution():
    s = FleetState("f")
    s.apply(env(state_of("r2", 1.0, x=4.0), "world", "main"))
    s.apply(env(HelpCall(robot="r2", pose=Pose(x=4, y=2), reason="battery", seq=1, t=1), "robot", "r2"))
    s.apply(env(HelpCall(robot="r2", pose=Pose(x=4, y=2), reason="battery", seq=2, t=2), "robot", "r2"))
    s.apply(env(WorldEvent(t=2.5, kind="collision", robot="r2", other="wall"), "world", "main"))
    s.apply(env(WorldEvent(t=2.6, kind="docked", robot="r2", other="s1"), "world", "main"))
    help_ = s.full()["help"]
    assert [(c["robot"], c["reason"], c["count"]) for c in help_["calls"]] == [("r2", "battery", 2)]
    assert [(a["kind"], a["x"]) for a in help_["alerts"]] == [("collision", 4.0)]  # docking is no alert
    assert s.full()["robots"]["r2"]["state"] == "help"
    s.apply_reply(HelpList(station="s1", calls=[HelpRecord(robot="r2", reason="battery", resolved=True)]))
    assert s.full()["robots"]["r2"]["state"] == "idle"
    assert s.full()["help"]["calls"][0]["resolved"] is True


def test_messages_it_does_not_show_are_counted_not_raised():
    s = FleetState("f")
    s.apply(env(Clock(t=1.0, step=20, dt=0.05), "world", "main"))
    s.apply(env(RobotInfo(robot="r3", cid_rows=12, cid_trained_at=30.0, committed_task="s1-0004"), "robot", "r3"))
    assert s.full()["clock"]["step"] == 20
    assert s.full()["robots"]["r3"]["cid_rows"] == 12 and s.full()["robots"]["r3"]["task"] == "s1-0004"
    from protocol.messages import StepDone

    key = KEYS.key(__import__("protocol").keys.STEP_DONE, "r3")
    s.apply(Envelope(key, KEYS.parse(key), StepDone(participant="r3", step=1)))
    assert s.full()["meta"]["dropped"] == {"StepDone": 1}


def test_planned_paths_follow_the_robots_plans_and_go_with_the_robot():
    s = FleetState("f")
    plan = PlannedPath(robot="r1", seq=3, t=1.0, goal=Point(x=9, y=4), points=[1.0, 2.0, 5.0, 2.0, 9.0, 4.0])
    s.apply(env(plan, "robot", "r1"))
    path = s.full()["paths"]["r1"]
    assert path == {"seq": 3, "t": 1.0, "goal": [9.0, 4.0], "points": [1.0, 2.0, 5.0, 2.0, 9.0, 4.0]}
    version = s.versions["paths"]
    s.apply(env(PlannedPath(robot="r1", seq=3, t=6.0, goal=Point(x=9, y=4), points=plan.points), "robot", "r1"))
    assert s.versions["paths"] == version, "the periodic repeat of the same plan is no change"
    s.apply(env(PlannedPath(robot="r1", seq=2, t=0.5, points=[0.0, 0.0, 1.0, 1.0]), "robot", "r1"))
    assert s.full()["paths"]["r1"]["seq"] == 3, "an older plan arriving late does not replace the newer"
    s.apply(env(PlannedPath(robot="r1", seq=4, t=7.0), "robot", "r1"))
    assert s.full()["paths"]["r1"]["points"] == [] and s.versions["paths"] > version  # stopped
    s.apply(env(plan, "robot", "r2"))
    s.apply(LivelinessChange("k", "robot", "r2", False))
    assert "r2" not in s.full()["paths"]


def test_blackboard_changes_fold_into_entries_and_keyframes_reset_them():
    s = FleetState("f")
    key = BtBlackboard(robot="r1", tick=1, t=0.0, entries={"battery": 99.5, "task": None, "pose": [1.0, 2.0, 0.0]},
                       full=True)  # fmt: skip
    s.apply(env(key, "robot", "r1"))
    s.apply(env(BtBlackboard(robot="r1", tick=6, t=0.5, entries={"task": "s1-0001"}, removed=["pose"]), "robot", "r1"))
    bb = json.loads(s.section_json("blackboard"))["r1"]
    assert bb["entries"] == {"battery": 99.5, "task": "s1-0001"} and bb["partial"] is False and bb["tick"] == 6
    # joined mid-run: only the changes, marked partial, until the robot's next keyframe
    late = FleetState("f")
    late.apply(env(BtBlackboard(robot="r1", tick=30, t=3.0, entries={"battery": 97.0}), "robot", "r1"))
    assert late.full()["blackboard"]["r1"]["partial"] is True
    late.apply(env(BtBlackboard(robot="r1", tick=200, t=10.0, entries={"docked": True}, full=True), "robot", "r1"))
    assert late.full()["blackboard"]["r1"] == {
        "tick": 200, "t": 10.0, "entries": {"docked": True}, "partial": False, "truncated": 0,
    }  # fmt: skip
    # a restarted robot (its tick starts again) does not keep the old entries
    late.apply(env(BtBlackboard(robot="r1", tick=2, t=11.0, entries={"battery": 50.0}), "robot", "r1"))
    assert late.full()["blackboard"]["r1"]["entries"] == {"battery": 50.0}
