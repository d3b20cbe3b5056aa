"""Robots that know their neighbours: each says where it is, how it moves and where it goes next
(``RobotIntent`` on its own key, a few times a second), and uses what the robots within a few metres said.

``IntentSender`` publishes this robot's intent: every ``period_s`` while it drives, every ``idle_period_s``
while it stands, and at once when it starts or stops or starts waiting. ``Neighbours`` keeps the latest
intent of every other robot and predicts where each one is now: along the path it announced at its speed
(it will drive there), or straight on when it announced none. Avoidance (``motion.PathFollower``) takes
those predictions as movers with known identity: the scan hits round a known robot are that robot (a packed
crowd is no longer one wall of static points), its centre is fitted to them, and its right of way
(``Neighbour.outranks``: task priority, then the lower id) decides who gives way at a narrow passage.

Everything is stamped with simulated time and, in lockstep, gated to its step like every other input, so
two runs with the same seed see the same intents at the same steps.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from protocol import keys
from protocol.messages import INTENT_MAX_POINTS, Pose, RobotIntent

from .context import Outbox

Point = tuple[float, float]

#: Below any task's priority (0..1000): a robot without a task gives way to every robot with one.
IDLE_PRIORITY = -1
#: Queued for a dock or giving way on purpose: gives way to everyone.
WAITING_PRIORITY = -2


def id_rank(robot: str) -> tuple:
    """Natural order of ids (r2 before r10): the lower one goes first between equal priorities."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", robot))


@dataclass
class Neighbour:
    """One other robot as its latest intent described it (world frame, simulated time ``t``)."""

    robot: str
    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float
    radius: float
    path: list[Point]
    priority: int
    waiting: bool

    @classmethod
    def of(cls, msg: RobotIntent) -> Neighbour:
        pts = msg.path
        path = [(pts[i], pts[i + 1]) for i in range(0, len(pts) - 1, 2)]
        return cls(msg.robot, msg.t, msg.pose.x, msg.pose.y, msg.pose.theta, msg.v, msg.w,
                   msg.radius, path, msg.priority, msg.waiting)  # fmt: skip

    def outranks(self, me: str, my_priority: int) -> bool:
        """Whether this neighbour has the right of way over robot ``me`` (higher priority, then lower id)."""
        if self.priority != my_priority:
            return self.priority > my_priority
        return id_rank(self.robot) < id_rank(me)

    def at(self, t: float, horizon_s: float = 1.5) -> tuple[float, float, float, float]:
        """Where it is at ``t`` and its velocity (x, y, vx, vy): along its path at its speed, else straight on."""
        dt = min(max(t - self.t, 0.0), horizon_s)
        speed = abs(self.v)
        if self.path and speed > 0.02 and self.v > 0:
            x, y, left = self.x, self.y, speed * dt
            hx, hy = math.cos(self.theta), math.sin(self.theta)
            for px, py in self.path:
                seg = math.dist((x, y), (px, py))
                if seg < 1e-6:
                    continue
                hx, hy = (px - x) / seg, (py - y) / seg
                if seg >= left:
                    return x + hx * left, y + hy * left, hx * speed, hy * speed
                x, y, left = px, py, left - seg
            return x, y, 0.0, 0.0  # the end of what it announced: it stops there
        vx, vy = self.v * math.cos(self.theta), self.v * math.sin(self.theta)
        return self.x + vx * dt, self.y + vy * dt, vx, vy


class Neighbours:
    """The latest intent of every other robot; ``near`` the fresh ones within ``range_m`` of a point."""

    def __init__(self, me: str, *, range_m: float = 4.0, keep_s: float = 3.0) -> None:
        self.me = me
        self.range_m = range_m
        self.keep_s = keep_s
        self.known: dict[str, Neighbour] = {}

    def on_intent(self, msg: RobotIntent) -> None:
        if msg.robot == self.me:
            return
        old = self.known.get(msg.robot)
        if old is None or msg.t >= old.t:
            self.known[msg.robot] = Neighbour.of(msg)

    def forget(self, robot: str) -> None:
        self.known.pop(robot, None)

    def near(self, x: float, y: float, t: float) -> list[Neighbour]:
        """Fresh neighbours within ``range_m``, in id order (so everything built from them is in a fixed order)."""
        out = []
        for robot in sorted(self.known):
            n = self.known[robot]
            if t - n.t > self.keep_s:
                continue
            if math.hypot(n.x - x, n.y - y) <= self.range_m + abs(n.v) * min(t - n.t, 1.5):
                out.append(n)
        return out


class IntentSender:
    """Publishes this robot's ``RobotIntent``; ``send`` is called once per step after the tree's tick."""

    def __init__(self, out: Outbox, robot: str, radius: float, *, period_s: float = 0.5, idle_period_s: float = 2.0,
                 ahead_m: float = 3.0) -> None:  # fmt: skip
        self.out = out
        self.robot = robot
        self.radius = radius
        self.period_s = period_s
        self.idle_period_s = idle_period_s
        self.ahead_m = ahead_m
        self._sent_at = -math.inf
        self._last: tuple[bool, bool] | None = None
        self.sent = 0

    def send(self, t: float, pose: Pose, v: float, w: float, path: Callable[[], list[Point]], priority: int,
             waiting: bool) -> None:  # fmt: skip
        moving = abs(v) > 0.02 or abs(w) > 0.05
        state = (moving, waiting)
        due = self.period_s if moving else self.idle_period_s
        if state == self._last and t - self._sent_at < due - 1e-9:
            return
        self._last, self._sent_at = state, t
        ahead = [] if waiting else ahead_of(pose, path(), self.ahead_m)
        msg = RobotIntent(robot=self.robot, t=t, pose=pose, v=round(v, 3), w=round(w, 3),
                          radius=self.radius, path=[round(c, 2) for p in ahead for c in p], priority=priority,
                          waiting=waiting)  # fmt: skip
        self.out.publish(keys.INTENT, msg)
        self.sent += 1


def ahead_of(pose: Pose, waypoints: list[Point], ahead_m: float) -> list[Point]:
    """The next ``ahead_m`` metres of ``waypoints`` from the robot's projection onto them (at most
    ``INTENT_MAX_POINTS`` points, the last one cut at ``ahead_m``)."""
    if len(waypoints) < 2:
        return []
    here = (pose.x, pose.y)
    best, best_d, proj = 1, math.inf, waypoints[0]
    for j in range(1, len(waypoints)):
        p = project(here, waypoints[j - 1], waypoints[j])
        d = math.dist(here, p)
        if d < best_d - 1e-9:
            best, best_d, proj = j, d, p
    out, at, left = [], proj, ahead_m
    for j in range(best, len(waypoints)):
        seg = math.dist(at, waypoints[j])
        if seg >= left:
            u = left / seg if seg > 1e-9 else 0.0
            out.append((at[0] + u * (waypoints[j][0] - at[0]), at[1] + u * (waypoints[j][1] - at[1])))
            break
        out.append(waypoints[j])
        at, left = waypoints[j], left - seg
        if len(out) >= INTENT_MAX_POINTS:
            break
    return out


def project(p: Point, a: Point, b: Point) -> Point:
    """The point of segment a-b nearest to p."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    if length2 < 1e-12:
        return a
    u = max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
    return a[0] + u * dx, a[1] + u * dy
