"""Driving to a point: plan on the map, follow the path with avoidance, replan when blocked.

The executor (GoTo, Handover) and the recharger (to a dock) share this. A replan marks what the scan
sees near the robot as blocked for the planner, so the new path goes around it. What blocked earlier
replans toward the same goal stays blocked for ``block_memory_s``: a robot that forgot it would swing
between two gaps of a row of parked robots, each gap blocked only while the robot stood at it. If
nothing is found the remembered blocks, then all dynamic blocks, are dropped and the plan tried again.
After ``max_failures`` plans in a row find nothing, the drive fails. ``Steering`` is how the skills use it:
one step toward a goal, and the command that step wants.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from protocol.messages import Pose, RangeScan

from .approach import approaches
from .context import RobotContext
from .motion import MotionLimits, PathFollower
from .planning.planner import scan_hits
from .tracks import Tracker

log = logging.getLogger("btfleet.robot.driver")

Point = tuple[float, float]
#: Discs (x, y, radius) a path must not enter.
KeepOut = tuple[tuple[float, float, float], ...]


@dataclass
class DriveStep:
    """What driving wants this step: a command and whether it arrived or gave up."""

    v: float = 0.0
    w: float = 0.0
    arrived: bool = False
    failed: bool = False
    reason: str = ""


class Driver:
    """Drives one goal at a time; ``step`` is called once per clock step while driving."""

    def __init__(
        self,
        planner,
        limits: MotionLimits,
        *,
        block_range: float = 2.0,
        block_memory_s: float = 60.0,
        max_failures: int = 5,
    ) -> None:
        self.planner = planner
        self.limits = limits
        self.block_range = block_range
        self.block_memory_s = block_memory_s
        #: (simulated time, map-frame points) of what blocked each replan toward the current goal.
        self.blocks: list[tuple[float, np.ndarray]] = []
        self.max_failures = max_failures
        self.goal: Point | None = None
        self.tolerance = limits.goal_tolerance
        self.keep_out: KeepOut = ()
        self.follower: PathFollower | None = None
        self.failures = 0
        self.replans = 0
        self._near_static: np.ndarray | None = None
        #: Moving things seen in the scan; kept across replans so their velocities stay known.
        self.tracker = Tracker(small_m=limits.small_blob_m)
        #: Simulated time of the next plan attempt after a failed one.
        self._retry_at = -math.inf
        #: Driving somewhere and not there yet, as of the step at ``stepped_at``: "trying to move".
        self.underway = False
        self.stepped_at = -math.inf
        #: Rises whenever the path being followed changes (a plan, a replan, a stop): what monitors watch.
        self.plan_seq = 0
        #: The neighbours near a pose at a time, with their right of way (the agent's; None: none known).
        self.crowd: Callable[[Pose, float], list] | None = None

    def on_map(self, pose: Pose, points: np.ndarray) -> np.ndarray:
        """Which scan points (robot frame) lie on the static map (within two cells of a wall or the edge)."""
        if self._near_static is None:
            blocked = self.planner.map.blocked
            near = blocked.copy()
            for dr in (-2, -1, 1, 2):
                near |= np.roll(blocked, dr, axis=0)
            for dc in (-2, -1, 1, 2):
                near |= np.roll(near, dc, axis=1)
            # The map's edge is a wall too (the world bounds it), though no cell inside is blocked.
            near[:2, :] = near[-2:, :] = near[:, :2] = near[:, -2:] = True
            self._near_static = near
        m = self.planner.map
        c, s_ = math.cos(pose.theta), math.sin(pose.theta)
        xs = pose.x + c * points[:, 0] - s_ * points[:, 1]
        ys = pose.y + s_ * points[:, 0] + c * points[:, 1]
        cols = np.floor((xs - m.origin_x) / m.resolution).astype(np.int64)
        rows = np.floor((ys - m.origin_y) / m.resolution).astype(np.int64)
        h, w = self._near_static.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        out = ~inside  # outside the map counts as wall
        out[inside] = self._near_static[rows[inside], cols[inside]]
        return out

    def go(self, goal: Point, tolerance: float | None = None, keep_out: KeepOut = ()) -> None:
        """Drive to ``goal`` from the next step on (a no-op when already driving there), planning around the
        discs ``keep_out`` ((x, y, radius): the approach of docks this robot does not hold)."""
        tol = tolerance if tolerance is not None else self.limits.goal_tolerance
        keep_out = tuple(keep_out)
        if (self.goal is not None and math.dist(goal, self.goal) < 1e-6 and tol == self.tolerance
                and keep_out == self.keep_out):  # fmt: skip
            return
        self.goal, self.tolerance, self.blocks, self.keep_out = goal, tol, [], keep_out
        if self.follower is not None:
            self.plan_seq += 1
        self.follower, self.failures, self._retry_at = None, 0, -math.inf

    def stop(self) -> None:
        if self.goal is not None or self.follower is not None:
            self.plan_seq += 1
        self.goal, self.follower, self.underway = None, None, False

    @property
    def giving_way(self) -> bool:
        """This step the follower waits for a neighbour with the right of way (``RobotIntent.waiting``)."""
        return self.follower is not None and self.follower.giving_way

    def waypoints(self) -> list[Point]:
        """The path being followed now, from where it was planned to the goal ([] when none)."""
        return list(self.follower.path) if self.follower is not None else []

    def remaining(self, pose: Pose, goal: Point) -> tuple[float, int] | None:
        """Length and segment count of the rest of the current path, if it leads to ``goal``.

        CanContinue needs this every check; reading it off the path being followed costs nothing,
        where a fresh plan costs milliseconds.
        """
        f = self.follower
        if f is None or self.goal is None or math.dist(goal, self.goal) > 1e-6:
            return None
        rest = f.path[f.index :]
        d = math.dist((pose.x, pose.y), rest[0]) + sum(math.dist(a, b) for a, b in itertools.pairwise(rest))
        return d, max(1, len(rest))

    def _plan(self, pose: Pose, scan: RangeScan | None, t: float) -> bool:
        start = (pose.x, pose.y)
        # Around everything remembered, then around what blocks the robot now, then the static map.
        attempts: list[list[np.ndarray]] = []
        if scan is not None:
            self._remember_blocks(pose, scan, t)
            attempts.append([p for _, p in self.blocks])
            if len(self.blocks) > 1:
                attempts.append([self.blocks[-1][1]])
        plan = None
        # The keep-out discs go with every attempt but the last; a start inside one may need that last.
        fences = [self._fences()] if self.keep_out else []
        for blocks in [*[[*fences, *a] for a in attempts], *([fences] if fences else []), []]:
            plan = self._plan_around(start, blocks)
            if plan is not None:
                break
        if scan is not None and plan is not None:
            via = ", ".join(f"({x:.1f}, {y:.1f})" for x, y in plan.waypoints[1:4])
            log.info("new path around %d of %d remembered blocks: %.1f m via %s", len(blocks), len(self.blocks),
                     plan.d, via)  # fmt: skip
        self.planner.clear_dynamic()
        if plan is None:
            self.failures += 1
            self._retry_at = t + 1.0
            return False
        self.failures = 0
        limits = dataclasses.replace(self.limits, goal_tolerance=self.tolerance)
        self.follower = PathFollower(list(plan.waypoints), limits, tracker=self.tracker, neighbours=self.crowd)
        self.plan_seq += 1
        return True

    def _fences(self) -> np.ndarray:
        """Points filling the keep-out discs, for the planner's blocks (which have one radius)."""
        out = []
        for x, y, r in self.keep_out:
            edge = max(r - 0.45, 0.0)  # blocked 0.6 m round each point: the outer ring reaches past r, for the follower
            for rr in np.unique(np.append(np.arange(0.0, edge, 0.3), edge)):
                n = max(1, int(2 * math.pi * rr / 0.3))
                a = np.arange(n) * (2 * math.pi / n)
                out.append(np.column_stack((x + rr * np.cos(a), y + rr * np.sin(a))))
        return np.vstack(out) if out else np.zeros((0, 2))

    def _plan_around(self, start: Point, blocks: list[np.ndarray]):
        """The static path read off a distance field (shared with the bids' estimates) when ``blocks``
        do not touch it; else an exact search around them."""
        self.planner.clear_dynamic()
        # As wide as the follower wants to stay from things that may move, so the path it is given
        # does not lead through a gap it will refuse (two parked robots 0.7 m apart).
        radius = self.limits.radius + max(self.limits.clearance, self.limits.dynamic_margin)
        for points in blocks:
            self.planner.block_points(points, radius)
        plan = self.planner.estimate(start, self.goal)
        if plan is not None and blocks and not self.planner.path_clear(plan.waypoints, dynamic=True):
            plan = self.planner.plan(start, self.goal, dynamic=True)
        return plan

    def _remember_blocks(self, pose: Pose, scan: RangeScan, t: float) -> None:
        """Keep what the scan sees within ``block_range`` (the obstacle that stopped the robot), and
        forget blocks older than ``block_memory_s``."""
        near = RangeScan(
            angle_min=scan.angle_min,
            angle_increment=scan.angle_increment,
            range_max=scan.range_max,
            ranges=[r if r <= self.block_range else scan.range_max for r in scan.ranges],
        )
        self.blocks = [(at, p) for at, p in self.blocks if t - at <= self.block_memory_s]
        self.blocks.append((t, scan_hits((pose.x, pose.y, pose.theta), near)))

    def step(self, pose: Pose, velocity: tuple[float, float], scan: RangeScan, t: float, dt: float) -> DriveStep:
        out = self._step(pose, velocity, scan, t, dt)
        self.underway, self.stepped_at = self.goal is not None and not (out.arrived or out.failed), t
        return out

    def _step(self, pose: Pose, velocity: tuple[float, float], scan: RangeScan, t: float, dt: float) -> DriveStep:
        if self.goal is None:
            return DriveStep()
        if math.dist((pose.x, pose.y), self.goal) <= self.tolerance:
            return DriveStep(arrived=True)
        if self.follower is None:
            if t < self._retry_at:
                return DriveStep()
            if not self._plan(pose, None, t):
                return self._failed()
        result = self.follower.step(pose, velocity, scan, t, dt, self.on_map)
        if result.arrived:
            return DriveStep(arrived=True)
        if result.replan:
            self.replans += 1
            log.info("replanning to (%.2f, %.2f) from (%.2f, %.2f)", *self.goal, pose.x, pose.y)
            if not self._plan(pose, scan, t):
                self.follower = None
                self.plan_seq += 1
                return self._failed()
            return DriveStep()
        return DriveStep(result.v, result.w)

    def _failed(self) -> DriveStep:
        if self.failures >= self.max_failures:
            goal = self.goal
            self.stop()
            return DriveStep(failed=True, reason=f"no path to ({goal[0]:.2f}, {goal[1]:.2f})")
        return DriveStep()


class Steering:
    """This step's velocity command: driving toward a goal with the ``Driver``, or standing (the default).

    The executor (GoTo, Handover), the recharger (to a dock) and the help signal (stand still) steer
    through it; the agent sends ``cmd`` once the tree has been ticked and resets it every step.
    """

    def __init__(self, driver: Driver, ctx: RobotContext) -> None:
        self.driver = driver
        self.ctx = ctx
        self.cmd: tuple[float, float] = (0.0, 0.0)
        #: Whether a drive to a goal waits: the robot stepped aside from there for a neighbour (``yielding``).
        self.held: Callable[[Point], bool] = lambda goal: False

    def toward(self, goal: Point, tolerance: float | None = None, keep_out: KeepOut | None = None) -> DriveStep:
        """Drive to ``goal`` for one step (planning first when it is new), around the ``keep_out`` discs
        (None: the docks' approach of every station it does not drive to, ``approach``); the command
        becomes ``cmd``."""
        if self.held(goal):
            self.cmd = (0.0, 0.0)
            return DriveStep()
        self.driver.go(goal, tolerance, approaches(self.ctx.map_stations, goal) if keep_out is None else keep_out)
        st = self.ctx.body.state
        step = self.driver.step(st.pose, (st.velocity.v, st.velocity.w), st.scan, self.ctx.now, self.ctx.dt)
        self.cmd = (step.v, step.w)
        return step

    def stop(self) -> None:
        self.driver.stop()
