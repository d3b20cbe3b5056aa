"""Everything ``btfleet robot`` can set, with its defaults: the one definition the options read."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from protocol.messages import Pose
from protocol.profiles import default as _profile


@dataclass
class RobotConfig:
    """Everything ``btfleet robot`` can set."""

    fleet: str
    id: str
    tree: Path | None = None
    cid_db: str = ":memory:"
    #: The profile the knobs below were taken from (protocol.profiles; explicit options win over it).
    profile: str = "default"
    cid_arch: str = _profile("cid_arch")
    #: The battery rule of the initial weights' synthetic data: ``words`` (5 %/min) or ``formula`` (dB = dT x 0.05).
    synthetic_battery: str = _profile("synthetic_battery")
    capabilities: tuple[str, ...] = ()
    max_v: float = 0.5
    max_w: float = 1.5
    max_acc: float = 0.5
    radius: float = 0.25
    spawn: Pose | None = None
    battery_capacity_wh: float | None = None
    battery_health: float | None = None
    initial_battery_pct: float | None = None
    #: The longest a CID check's answer (CanContinue, CanReturn) is kept, simulated seconds; it is recomputed
    #: sooner when the robot moved, its battery or its speed changed (``checks.MOVE_M`` and the others).
    check_period_s: float = _profile("check_period_s")
    #: CanContinue/CanReturn's V: ``cruise`` (``checks.CruiseSpeed``) or ``current`` (this tick's reading).
    check_speed: str = _profile("check_speed")
    #: A CanContinue that failed stays false for that assignment.
    continue_latch: bool = _profile("continue_latch")
    #: Bid-time gates: CANNOT where CanContinue would fail at the task's start, or for a task given up.
    bid_gate: bool = _profile("bid_gate")
    #: Simulated seconds a free robot may hold an award back while a round it bid better for is open.
    award_hold_s: float = _profile("award_hold_s")
    #: Tasks the robot takes on after the one under way (bidding for them while committed); 0: none.
    queue_depth: int = _profile("queue_depth")
    info_period_s: float = 2.0
    #: The planned path is sent on every change and again this often (simulated s) for late monitors.
    plan_period_s: float = 5.0
    #: Blackboard changes are sent at most this often; every entry again each keyframe (simulated s).
    blackboard_period_s: float = 0.5
    blackboard_keyframe_s: float = 10.0
    #: A RobotState older than this fails Perception.
    stale_s: float = 2.0
    #: Wanting to move without getting 0.5 m anywhere for this long means the robot cannot move.
    stuck_s: float = 30.0
    retrain_threshold: float = 0.2
    retrain_min_rows: int = 20
    retrain_epochs: int = 100
    seed: int = 0
    #: A directory the robots of a run share their distance fields through (planning/fields.py).
    field_cache: str | None = None
    connect_timeout_s: float = 20.0
    #: What the robot drives: ``world`` (btfleet's world) or ``ros2`` (``ros2``: a platforms.ros2.Ros2Settings).
    platform: str = "world"
    ros2: object | None = None
    extra: dict = field(default_factory=dict)
