"""What a robot perceives: a planar range scan, and collision bookkeeping.

Ray ``i`` leaves the robot's centre at heading ``theta + angle_min + i * angle_increment`` and reads the
distance to the first shape it meets (walls, other robots, dynamic obstacles), or ``range_max`` if none.
The robot's own shape is skipped because the query filter shares its non-zero group.

A world casts every robot's rays every step. ``RayCaster`` casts all of them at once in numpy: Chipmunk's
own segment-query rules (``cpPolyShapeSegmentQuery``: an edge counts only when the ray starts on its outer
side, the hit within the edge's ends; ``CircleSegmentQuery``: the nearer root, only when it lies on the
ray, so a ray that starts inside a shape does not see it; radius-0 queries), evaluated for every (ray,
static edge near the robot) and (ray, other body) pair, and the nearest hit per ray. It matches pymunk's
``segment_query_first`` to rounding (``tests/world_server/test_sensors.py``, against pymunk on random
scenes). ``Scanner.ranges`` is the pymunk query itself (Chipmunk's first-hit query with one reused result
buffer), kept as the reference and for one-off scans.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from protocol.messages import RangeScan

from .params import SensorParams

try:  # pymunk's own cffi binding: the query without the per-ray Python objects
    from pymunk._chipmunk_cffi import ffi as _ffi
    from pymunk._chipmunk_cffi import lib as _lib
except ImportError:  # pragma: no cover - another pymunk layout: the public wrapper
    _ffi = _lib = None


#: Chipmunk's CPFLOAT_MIN: the smallest positive double, so a ray parallel to an edge divides by it, not 0.
_TINY = float(np.finfo(float).tiny)


class Scanner:
    """A range sensor with fixed rays; ``scan`` returns one ``RangeScan`` per call."""

    def __init__(self, p: SensorParams) -> None:
        self.p = p
        self.angle_min = -p.fov / 2
        full = p.fov >= 2 * math.pi - 1e-9
        self.angle_increment = p.fov / (p.rays if full else max(p.rays - 1, 1))
        self.angles = self.angle_min + self.angle_increment * np.arange(p.rays)
        self._info = _ffi.new("cpSegmentQueryInfo *") if _ffi is not None else None

    def ranges(self, space: pymunk.Space, x: float, y: float, theta: float, filt: pymunk.ShapeFilter) -> list[float]:
        rmax = self.p.range_max
        dx = np.cos(self.angles + theta) * rmax
        dy = np.sin(self.angles + theta) * rmax
        ends = zip((dx + x).tolist(), (dy + y).tolist(), strict=True)
        start = (x, y)
        if self._info is None:
            query = space.segment_query_first
            return [rmax if (hit := query(start, end, 0.0, filt)) is None else hit.alpha * rmax for end in ends]
        query, info, null, cp_space = _lib.cpSpaceSegmentQueryFirst, self._info, _ffi.NULL, space._space
        return [rmax if query(cp_space, start, end, 0.0, filt, info) == null else info.alpha * rmax for end in ends]

    def scan(self, space: pymunk.Space, x: float, y: float, theta: float, filt: pymunk.ShapeFilter) -> RangeScan:
        return self.message(self.ranges(space, x, y, theta, filt))

    def message(self, ranges: list[float]) -> RangeScan:
        return RangeScan(
            angle_min=self.angle_min, angle_increment=self.angle_increment, range_max=self.p.range_max, ranges=ranges
        )


class RayCaster:
    """Every robot's rays against the static shapes (edges indexed by grid cell) and the moving circles."""

    def __init__(self, scanner: Scanner, static: list[pymunk.Poly]) -> None:
        self.scanner = scanner
        a, b = [], []
        for poly in static:
            verts = [tuple(v) for v in poly.get_vertices()]  # static body at the origin: world coordinates
            for i, v in enumerate(verts):
                a.append(verts[i - 1])
                b.append(v)
        self.a = np.array(a, float).reshape(-1, 2)
        self.b = np.array(b, float).reshape(-1, 2)
        e = self.b - self.a
        self.n = np.column_stack((e[:, 1], -e[:, 0])) / np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)[:, None]
        self.c = np.einsum("ij,ij->i", self.b, self.n)  # n . v0 (Chipmunk's plane offset)
        self.dt_min = self.n[:, 0] * self.a[:, 1] - self.n[:, 1] * self.a[:, 0]
        self.dt_max = self.n[:, 0] * self.b[:, 1] - self.n[:, 1] * self.b[:, 0]
        self._index()

    def _index(self) -> None:
        """Edges whose box comes within ``range_max`` of each cell of a ``range_max`` grid."""
        r = self.scanner.p.range_max
        self.cell = r
        if not len(self.a):
            self.x0 = self.y0 = 0.0
            self.cells = np.zeros((1, 1), object)
            return
        lo, hi = np.minimum(self.a, self.b), np.maximum(self.a, self.b)
        self.x0, self.y0 = float(lo[:, 0].min() - r), float(lo[:, 1].min() - r)
        nx = int((hi[:, 0].max() + r - self.x0) // r) + 1
        ny = int((hi[:, 1].max() + r - self.y0) // r) + 1
        cells = np.empty((ny, nx), object)
        for j in range(ny):
            for i in range(nx):
                cx0, cy0 = self.x0 + i * r, self.y0 + j * r
                near = (
                    (lo[:, 0] <= cx0 + 2 * r)
                    & (hi[:, 0] >= cx0 - r)
                    & (lo[:, 1] <= cy0 + 2 * r)
                    & (hi[:, 1] >= cy0 - r)
                )
                cells[j, i] = np.flatnonzero(near)
        self.cells = cells

    def _near(self, x: float, y: float) -> np.ndarray:
        i, j = int((x - self.x0) // self.cell), int((y - self.y0) // self.cell)
        ny, nx = self.cells.shape
        if 0 <= i < nx and 0 <= j < ny and self.cells[j, i] is not None:
            return self.cells[j, i]
        return np.arange(len(self.a))  # off the indexed area: every edge

    def ranges(self, pose: np.ndarray, circles: np.ndarray, radii: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """(robots, rays) distances. ``pose``: (robots, 3) x, y, theta; ``circles``/``radii``: every body's
        centre and radius; ``owner``: the robot each body is (its rays skip it), -1 for the others.

        Only the rays that can meet a thing are tested against it: each edge within range, and each body,
        covers an interval of directions seen from the robot, and the rays in it become (ray, thing) pairs.
        """
        sc = self.scanner
        rmax, k = sc.p.range_max, len(sc.angles)
        m = len(pose)
        out = np.full(m * k, 1.0)
        if not m:
            return out.reshape(0, k)
        ang = pose[:, 2:3] + sc.angles[None, :]
        dx, dy = (np.cos(ang) * rmax).ravel(), (np.sin(ang) * rmax).ravel()
        if len(self.a):
            self._edges(pose, dx, dy, out)
        if len(circles):
            self._circles(pose, dx, dy, circles, radii, owner, out)
        return (out * rmax).reshape(m, k)

    def _rays(self, robot: np.ndarray, first: np.ndarray, span: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Flat ray indices (robot * rays + k) of the rays of ``robot`` whose direction lies within
        ``[first, first + span]`` (absolute angles), one row per (robot, thing) pair: (ray, pair) arrays."""
        sc = self.scanner
        n, inc = len(sc.angles), sc.angle_increment
        lo = np.mod(first - pose[robot, 2] - sc.angle_min - 1e-9, 2 * math.pi)  # from the first ray
        hi = lo + span + 2e-9
        k0 = np.ceil(lo / inc).astype(np.int64)
        k1 = np.floor(hi / inc).astype(np.int64)
        count = np.maximum(k1 - k0 + 1, 0)
        pair = np.repeat(np.arange(len(robot)), count)
        if not pair.size:
            return np.zeros(0, np.int64), pair
        starts = np.cumsum(count) - count
        kk = k0[pair] + np.arange(pair.size) - starts[pair]
        turns = round(2 * math.pi / inc)
        if abs(turns * inc - 2 * math.pi) < 1e-9:
            kk %= turns  # rays all round: an interval may run past the last ray back to the first
        keep = (kk >= 0) & (kk < n)
        return robot[pair[keep]] * n + kk[keep], pair[keep]

    def _edges(self, pose, dx, dy, out) -> None:
        near = [self._near(x, y) for x, y in pose[:, :2].tolist()]
        robot = np.repeat(np.arange(len(pose)), [len(e) for e in near])
        if not robot.size:
            return
        edge = np.concatenate(near)
        ox, oy = pose[robot, 0], pose[robot, 1]
        ax, ay, bx, by = self.a[edge, 0] - ox, self.a[edge, 1] - oy, self.b[edge, 0] - ox, self.b[edge, 1] - oy
        ex, ey = bx - ax, by - ay
        u = np.clip(-(ax * ex + ay * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
        gap = np.hypot(ax + u * ex, ay + u * ey)  # the robot's distance to the edge
        live = gap <= self.scanner.p.range_max
        robot, edge, ax, ay, bx, by, gap = robot[live], edge[live], ax[live], ay[live], bx[live], by[live], gap[live]
        t_a, t_b = np.arctan2(ay, ax), np.arctan2(by, bx)
        span = np.mod(t_b - t_a, 2 * math.pi)
        first = np.where(span <= math.pi, t_a, t_b)
        span = np.where(span <= math.pi, span, 2 * math.pi - span)
        span = np.where(gap < 1e-9, 2 * math.pi, span)  # on the edge itself: every ray
        ray, pair = self._rays(robot, first, span, pose)
        edge = edge[pair]
        nx, ny = self.n[edge, 0], self.n[edge, 1]
        px0, py0 = pose[robot[pair], 0], pose[robot[pair], 1]
        an = px0 * nx + py0 * ny
        d = an - self.c[edge]
        bn = (px0 + dx[ray]) * nx + (py0 + dy[ray]) * ny
        with np.errstate(all="ignore"):  # rays behind an edge divide by ~0: they fail the tests below anyway
            t = d / np.maximum(an - bn, _TINY)
            px, py = px0 + t * dx[ray], py0 + t * dy[ray]
            dt = nx * py - ny * px
            hit = (d >= 0) & (t >= 0) & (t <= 1) & (dt >= self.dt_min[edge]) & (dt <= self.dt_max[edge])
        np.minimum.at(out, ray[hit], t[hit])

    def _circles(self, pose, dx, dy, circles, radii, owner, out) -> None:
        m = len(pose)
        robot = np.repeat(np.arange(m), len(circles))
        body = np.arange(m * len(circles)) % len(circles)
        cx, cy = circles[body, 0] - pose[robot, 0], circles[body, 1] - pose[robot, 1]
        dist = np.hypot(cx, cy)
        r = radii[body]
        # a ray starting inside a body does not see it (Chipmunk's nearer root is behind the start)
        live = (owner[body] != robot) & (dist > r) & (dist - r <= self.scanner.p.range_max)
        robot, body, cx, cy, dist, r = robot[live], body[live], cx[live], cy[live], dist[live], r[live]
        half = np.arcsin(np.minimum(r / dist, 1.0))
        ray, pair = self._rays(robot, np.arctan2(cy, cx) - half, 2 * half, pose)
        body = body[pair]
        # Chipmunk's CircleSegmentQuery with a = ray start, b = ray end, relative to the centre
        dax, day = -cx[pair], -cy[pair]
        dbx, dby = dax + dx[ray], day + dy[ray]
        aa, ab, bb = dax * dax + day * day, dax * dbx + day * dby, dbx * dbx + dby * dby
        qa, qb = aa - 2.0 * ab + bb, ab - aa
        det = qb * qb - qa * (aa - radii[body] ** 2)
        with np.errstate(all="ignore"):
            t = (-qb - np.sqrt(det)) / qa
            hit = (det >= 0) & (t >= 0) & (t <= 1)
        np.minimum.at(out, ray[hit], t[hit])


class CollisionLog:
    """Counts collisions by kind: a new contact of a robot with a wall, robot or obstacle it was not touching.

    Contacts are tracked per (robot, other shape) through pymunk's begin/separate callbacks; a robot sliding
    along one wall made of several merged rectangles counts once, because a collision is counted only when
    the robot goes from touching no shape of that kind to touching one.
    """

    def __init__(self) -> None:
        self.touching: dict[tuple[int, str], int] = {}
        #: New collisions since the last ``take``: (robot index, kind, other's name).
        self.new: list[tuple[int, str, str]] = []

    def begin(self, robot: int, kind: str, other: str) -> None:
        key = (robot, kind)
        n = self.touching.get(key, 0)
        if n == 0:
            self.new.append((robot, kind, other))
        self.touching[key] = n + 1

    def separate(self, robot: int, kind: str) -> None:
        key = (robot, kind)
        self.touching[key] = max(self.touching.get(key, 0) - 1, 0)

    def take(self) -> list[tuple[int, str, str]]:
        out, self.new = self.new, []
        return out
