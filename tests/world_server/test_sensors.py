"""The world's batched ray cast (``sensors.RayCaster``) against pymunk's own first-hit segment query.

Real pymunk worlds: the built-in ``paper`` map with robots and moving obstacles, a generated map of many
rectangles and polygons, robots placed at random (against walls, touching each other, in the open), and
after physics steps. Every ray must read what ``Scanner.ranges`` (``cpSpaceSegmentQueryFirst``) reads, to
rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from world_server.bodies import RobotSpec
from world_server.maps import load_map
from world_server.world import World


def _reference(world: World, i: int) -> list[float]:
    x, y, th = world.pose[i]
    return world.scanner.ranges(world.space, float(x), float(y), float(th), world.robots[i].query_filter)


def _fill(world: World, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.map.bounds
    placed = 0
    while placed < n:
        x, y = rng.uniform(x0 + 0.5, x1 - 0.5), rng.uniform(y0 + 0.5, y1 - 0.5)
        try:
            world.add_robot(RobotSpec(id=f"r{placed}", radius=0.25), (x, y, rng.uniform(-math.pi, math.pi)))
        except ValueError:  # blocked: somewhere else
            continue
        placed += 1


def _check(world: World) -> int:
    rays = 0
    for i in range(len(world.robots)):
        got = world.scan(i).ranges
        want = _reference(world, i)
        assert got == pytest.approx(want, abs=1e-9), (i, world.pose[i])
        rays += len(got)
    return rays


@pytest.mark.parametrize("name, obstacles", [("paper", 12), ("paper", 0)])
def test_batched_scans_match_pymunk_on_a_built_in_map(name, obstacles):
    world = World(load_map(name), seed=3, obstacles=obstacles)
    _fill(world, 12, seed=1)
    hits = _check(world)
    world.drive.v[:] = 0.4  # drive for a while: bodies touch walls and each other
    world.drive.w[:] = np.linspace(-1, 1, len(world.robots))
    for _ in range(40):
        world.step()
    hits += _check(world)
    assert hits == 2 * 12 * len(world.scanner.angles)


def test_batched_scans_match_pymunk_among_many_shapes(tmp_path):
    rng = np.random.default_rng(7)
    rects = []
    for _ in range(60):
        x, y = rng.uniform(1, 28, size=2)
        w, h = rng.uniform(0.2, 2.5, size=2)
        rects.append(f"  {{ rect = [{x:.2f}, {y:.2f}, {x + w:.2f}, {y + h:.2f}] }},")
    tri = "  { polygon = [[20, 20], [24, 21], [22, 25]] },"
    path = tmp_path / "many.toml"
    body = "\n".join(rects)
    path.write_text(
        f'name = "many"\nbounds = [0.0, 0.0, 30.0, 30.0]\nresolution = 0.1\nobstacles = [\n{body}\n{tri}\n]\n'
    )
    world = World(load_map(str(path)), seed=1)
    _fill(world, 25, seed=2)
    # touching robots: one ray starts inside nobody's shape but grazes a neighbour
    assert _check(world) == 25 * len(world.scanner.angles)


def test_a_robot_does_not_see_itself_and_sees_a_neighbour():
    world = World(load_map("paper"), seed=0)
    _fill(world, 1, seed=4)
    x, y, _ = world.pose[0]
    world.add_robot(RobotSpec(id="n", radius=0.25), (float(x) + 1.0, float(y), 0.0))
    ranges = world.scan(0).ranges
    assert min(ranges) >= 0.7  # own shape skipped, the neighbour 1 m away seen at 0.75 m
    assert ranges == pytest.approx(_reference(world, 0), abs=1e-9)
