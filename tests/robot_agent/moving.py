"""Synthetic moving circles for motion tests: a range scan of them and a unicycle robot that meets them.

No world: the robot is integrated with the world drive's limits (acceleration, a step of command lag)
and circles move in straight lines, so the avoidance math is tested on its own.
"""

from __future__ import annotations

import math

from protocol.messages import Pose, RangeScan
from robot_agent.motion import PathFollower, wrap
from robot_agent.tracks import Track

ROBOT_R = 0.25


def circle(x: float, y: float, vx: float = 0.0, vy: float = 0.0, r: float = 0.3) -> Track:
    """A circle of radius ``r`` that moves in a straight line from (x, y) at t = 0."""
    return Track(id=0, x=x, y=y, radius=r, t=0.0, vx=vx, vy=vy)


def scan_of(pose: Pose, circles: list[tuple[float, float, float]], n: int = 72, range_max: float = 5.0) -> RangeScan:
    """A full-circle scan from ``pose`` of circles (x, y, r), rays from -pi as the world casts them."""
    ranges = []
    for i in range(n):
        a = pose.theta - math.pi + i * 2 * math.pi / n
        dx, dy = math.cos(a), math.sin(a)
        best = range_max
        for cx, cy, r in circles:
            fx, fy = pose.x - cx, pose.y - cy
            b = fx * dx + fy * dy
            disc = b * b - (fx * fx + fy * fy - r * r)
            if disc >= 0 and -b - math.sqrt(disc) > 0:
                best = min(best, -b - math.sqrt(disc))
        ranges.append(best)
    return RangeScan(angle_min=-math.pi, angle_increment=2 * math.pi / n, range_max=range_max, ranges=ranges)


def meet(follower: PathFollower, pose: Pose, circles: list[Track], seconds: float, dt: float = 0.1, see=True):
    """Drive ``follower`` among moving ``circles``; returns (final pose, closest surface gap, arrived).

    Commands act one step late and velocity changes within the drive's acceleration limits.
    """
    lim = follower.limits
    v = w = 0.0
    pending = (0.0, 0.0)
    closest = math.inf
    for k in range(round(seconds / dt)):
        t = k * dt
        seen = [(*c.at(t), c.radius) for c in circles] if see else []
        result = follower.step(pose, (v, w), scan_of(pose, seen), t, dt)
        if result.arrived:
            return pose, closest, True
        target, pending = pending, (result.v, result.w)
        v += max(-lim.max_acc * dt, min(lim.max_acc * dt, target[0] - v))
        w += max(-lim.max_acc / lim.radius * dt, min(lim.max_acc / lim.radius * dt, target[1] - w))
        theta = pose.theta + w * dt
        pose = Pose(x=pose.x + v * math.cos(theta) * dt, y=pose.y + v * math.sin(theta) * dt, theta=wrap(theta))
        for c in circles:
            cx, cy = c.at(t + dt)
            closest = min(closest, math.dist((pose.x, pose.y), (cx, cy)) - c.radius - ROBOT_R)
    return pose, closest, False
