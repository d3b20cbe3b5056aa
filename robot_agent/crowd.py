"""Avoidance among robots that know each other: known neighbours as movers, right of way, and a braking shield.

- ``known_movers``: the scan hits round each neighbour's predicted position are that neighbour (they are
  taken out of the static points and the tracker's input); its centre is fitted to them and it becomes a
  mover (x, y, vx, vy, contact distance) in the robot frame with the velocity it announced.
- ``give_way``: the right of way at narrow passages. A robot that a higher-ranked neighbour (task
  priority, then the lower id) is about to drive through, or next to, waits: on a safe point beside that
  neighbour's announced path when it stands on it, else where it is.
- ``shield``: the last check on a command. The robot must be able to stop, after its command latency,
  before it touches anything straight ahead (behind, when reversing): a static point, a tracked thing, or a
  neighbour, which is itself braking (its own stopping distance is shared out, reciprocally). Whatever the
  sampler chose, the robot never drives into something it sees. A tracked thing that walks at the robot
  and will reach it within the latency + 0.3 s, when no move escapes it any more, makes it stop (a
  protective stop): people and carts do not avoid robots, and being walked into standing is better than
  driving into someone.

All of it is plain computation on the step's pose, scan, intents and simulated time: deterministic.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from protocol.messages import Pose

from .neighbours import Neighbour
from .tracks import fit_circle

#: A scan hit this close to a neighbour's outline (beyond its radius) is that neighbour.
OWN_HIT_M = 0.15
#: Gap kept to anything straight ahead after braking.
SHIELD_GAP_M = 0.05


@dataclass(frozen=True)
class Known:
    """A neighbour in the robot frame this step: the mover row and whether it has the right of way."""

    row: tuple[float, float, float, float, float]
    first: bool
    neighbour: Neighbour


def known_movers(pose: Pose, t: float, points: np.ndarray, near: list[tuple[Neighbour, bool]],
                 radius: float) -> tuple[list[Known], np.ndarray]:  # fmt: skip
    """The neighbours as robot-frame movers, and which scan points (robot frame) belong to them."""
    mine = np.zeros(points.shape[0], dtype=bool)
    out = []
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    for n, first in near:
        x, y, vx, vy = n.at(t)
        dx, dy = x - pose.x, y - pose.y
        rx, ry = c * dx + s * dy, -s * dx + c * dy
        if points.shape[0]:
            d = np.hypot(points[:, 0] - rx, points[:, 1] - ry)
            hits = d <= n.radius + OWN_HIT_M
            if hits.any():
                mine |= hits
                if int(hits.sum()) >= 2:  # the scan is fresher than the intent: fit its centre to the hits
                    rx, ry = (float(v) for v in fit_circle(points[hits], np.asarray((rx, ry)), n.radius))
        out.append(Known((rx, ry, c * vx + s * vy, -s * vx + c * vy, radius + n.radius), first, n))
    return out, mine


def give_way(pose: Pose, radius: float, known: list[Known], static: np.ndarray, v_now: float = 0.0, *,
             reach_m: float = 3.5, margin_m: float = 0.2) -> tuple[tuple[float, float], str] | None:  # fmt: skip
    """Where to wait for a higher-ranked neighbour about to pass (robot frame; (0, 0): here) and who it is,
    or None.

    Only a neighbour whose announced way leads towards this robot (not one behind it going the same way;
    it may stand for the moment, held up by this very robot), is within
    ``reach_m`` and whose announced path passes within both radii and ``margin_m`` of it counts, and only
    where the way between them is too narrow for the two to pass each other (``_narrow``: a doorway, a
    gap between parked robots; in a wider corridor both keep right instead). Standing on
    that path, the robot moves to the nearest point beside it (0.6 to 1.6 m away, its own right side first,
    clear of the path, of static points and of other neighbours); next to it, it stands. With no such point
    it backs away from the neighbour.
    """
    for k in known:
        n = k.neighbour
        kx, ky = k.row[:2]
        if not k.first or n.waiting or not n.path or math.hypot(kx, ky) > reach_m:
            continue  # it does not want to go anywhere (it may stand only because this robot is in its way)
        path = [(kx, ky), *_robot_frame(pose, n.path)]
        hx, hy = _heading(path)
        if -(kx * hx + ky * hy) <= 0.0 or (v_now > 0.1 and hx > 0.0):
            continue  # its way does not lead at this robot, or it goes this robot's way
        clear = radius + n.radius + margin_m
        off = _distance_to_path((0.0, 0.0), path)
        if off > clear or not _narrow(kx, ky, static, 2 * (radius + n.radius) + 2 * margin_m):
            continue  # out of its way, or room to pass each other (both keep right: ``keep_right``)
        if off > radius + n.radius:
            return (0.0, 0.0), n.robot  # beside its way: stand still and let it pass
        spot = _aside(path, clear, radius, known, static)
        return spot or (-0.6 * kx / max(math.hypot(kx, ky), 1e-9), -0.6 * ky / max(math.hypot(kx, ky), 1e-9)), n.robot
    return None


#: Directions to look for a spot beside a neighbour's way, the robot's own right first (a fixed convention,
#: so two robots giving way to each other's neighbours do not pick the same side by chance).
_SIDES = sorted(
    (i * math.pi / 8 for i in range(16)), key=lambda a: (abs(math.remainder(a + math.pi / 2, 2 * math.pi)), a)
)


def _aside(path, clear: float, radius: float, known: list[Known], static: np.ndarray) -> tuple[float, float] | None:
    for dist in (0.6, 0.9, 1.2, 1.6):
        for a in _SIDES:
            p = (dist * math.cos(a), dist * math.sin(a))
            if _distance_to_path(p, path) < clear + 0.05:
                continue
            if static.shape[0] and float(np.hypot(static[:, 0] - p[0], static[:, 1] - p[1]).min()) < radius + 0.2:
                continue
            if any(math.hypot(k.row[0] - p[0], k.row[1] - p[1]) < k.row[4] + 0.1 for k in known):
                continue
            return p
    return None


def _heading(path: list[tuple[float, float]]) -> tuple[float, float]:
    """The unit direction of a path's first segment longer than 5 cm ((0, 0) if none)."""
    for a, b in itertools.pairwise(path):
        d = math.dist(a, b)
        if d > 0.05:
            return (b[0] - a[0]) / d, (b[1] - a[1]) / d
    return 0.0, 0.0


def _narrow(kx: float, ky: float, static: np.ndarray, need_m: float) -> bool:
    """Whether the way from this robot to a neighbour at (kx, ky) (robot frame) is narrower than ``need_m``
    somewhere: at points every 0.3 m along it, the free width across it between the static points nearest
    on either side (a side with none is open)."""
    dist = math.hypot(kx, ky)
    if static.shape[0] == 0 or dist < 1e-6:
        return False
    dx, dy = kx / dist, ky / dist
    along = static[:, 0] * dx + static[:, 1] * dy
    across = -static[:, 0] * dy + static[:, 1] * dx
    for c in np.arange(0.0, dist + 1e-9, 0.3):
        near = np.abs(along - c) < 0.3
        left, right = across[near & (across > 0)], -across[near & (across < 0)]
        if left.size and right.size and float(left.min() + right.min()) < need_m:
            return True
    return False


def keep_right(known: list[Known], static: np.ndarray, *, ahead_m: float = 3.0, lateral_m: float = 1.0,
               shift_m: float = 0.3, room_m: float = 0.6) -> float:  # fmt: skip
    """How far to the right to steer (metres; 0: not at all) for neighbours coming the other way: each robot
    keeps to its right, so two that meet head-on pass left side to left side instead of both swerving the
    same way. Only a neighbour ahead within ``ahead_m``, at most ``lateral_m`` to either side and heading
    against this robot counts, and only where nothing static lies within ``room_m`` to the right over the
    next 2 m (in a doorway the shift would only push the robot into the frame)."""
    if static.shape[0]:
        x, y = static[:, 0], static[:, 1]
        if bool(((x > -0.3) & (x < 2.0) & (y < 0.0) & (y > -room_m)).any()):
            return 0.0
    for k in known:
        kx, ky, kvx, _ = k.row[:4]
        if 0.0 < kx < ahead_m and abs(ky) < lateral_m and kvx < -0.05:
            return shift_m
    return 0.0


def _robot_frame(pose: Pose, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return [(c * (x - pose.x) + s * (y - pose.y), -s * (x - pose.x) + c * (y - pose.y)) for x, y in pts]


def _distance_to_path(p: tuple[float, float], path: list[tuple[float, float]]) -> float:
    if len(path) == 1:
        return math.dist(p, path[0])
    best = math.inf
    for a, b in itertools.pairwise(path):
        dx, dy = b[0] - a[0], b[1] - a[1]
        length2 = dx * dx + dy * dy
        u = 0.0 if length2 < 1e-12 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length2))
        best = min(best, math.hypot(p[0] - a[0] - u * dx, p[1] - a[1] - u * dy))
    return best


def shield(cmd: tuple[float, float], current_v: float, static: np.ndarray, movers: np.ndarray, known: list[Known],
           radius: float, max_acc: float, latency_s: float) -> tuple[float, float]:  # fmt: skip
    """``cmd`` with its speed cut so that the robot can still stop before touching what lies straight ahead.

    Free distance: along the robot's axis (in the direction it drives) to the first point of contact with a
    static point (``radius``), a tracked mover or a neighbour (their contact distance). A neighbour closing
    in also brakes: its stopping distance is taken off the free distance. The speed allowed is the one
    that stops within what is left after the latency (at the current speed) and ``SHIELD_GAP_M``; when
    braking from the current speed already needs all of that, the command is to stop.
    """
    v, w = cmd
    if abs(v) < 1e-3:
        return cmd
    if _protective_stop(current_v, movers, max_acc, latency_s):
        return 0.0, w
    sign = 1.0 if v > 0 else -1.0
    free = math.inf
    if static.shape[0]:
        ahead = sign * static[:, 0]
        side = np.abs(static[:, 1])
        inside = (ahead > 0) & (side < radius)
        if inside.any():
            free = float((ahead[inside] - np.sqrt(radius * radius - side[inside] ** 2)).min())
    rows = [tuple(m) for m in movers] + [k.row for k in known]
    for x, y, vx, _vy, contact in rows:
        ahead, side = sign * x, abs(y)
        if ahead <= 0 or side >= contact:
            continue
        closing = max(0.0, -sign * vx)
        stop = closing * latency_s + closing * closing / (2 * max_acc)
        free = min(free, ahead - math.sqrt(contact * contact - side * side) - stop)
    left = free - SHIELD_GAP_M - abs(current_v) * latency_s
    if left <= current_v * current_v / (2 * max_acc):
        return 0.0, w  # braking from the speed it has now is all that still stops it in time
    return (sign * min(abs(v), math.sqrt(2 * max_acc * left)), w)


def _protective_stop(current_v: float, movers: np.ndarray, max_acc: float, latency_s: float) -> bool:
    """Whether a tracked thing (a person, a cart: it does not avoid) will touch the robot within the latency and
    0.3 s, when no move escapes it any more: then the robot stops rather than be hit while driving (it turns,
    if it wants). Earlier, the sampler's side-step beats standing (``tests/robot_agent/test_avoid_moving.py``)."""
    if movers.shape[0] == 0:
        return False
    soon = latency_s + 0.3  # only what no move can escape any more: earlier, side-stepping beats standing
    for x, y, vx, vy, contact in movers:
        if math.hypot(vx, vy) < 0.1:
            continue  # a thing standing is the sampler's and the straight-ahead check's to keep clear of
        rx, ry = vx - current_v, vy  # its velocity relative to the robot (robot frame)
        gap = math.hypot(x, y) - contact
        if gap <= 0.0:
            return True
        closing = -(x * rx + y * ry) / max(math.hypot(x, y), 1e-9)
        if closing > 0.05 and gap / closing < soon and _passes_within(x, y, rx, ry, contact):
            return True
    return False


def _passes_within(x: float, y: float, rx: float, ry: float, contact: float) -> bool:
    """Whether a thing at (x, y) moving at (rx, ry) relative to the robot comes within ``contact`` of it."""
    speed2 = rx * rx + ry * ry
    if speed2 < 1e-12:
        return math.hypot(x, y) < contact
    u = max(0.0, -(x * rx + y * ry) / speed2)
    return math.hypot(x + u * rx, y + u * ry) < contact
