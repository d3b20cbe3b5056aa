"""Distance fields as estimates: optimal and collision-free like the search, straight on ties, shared on disk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.planning import GridMap, Planner
from robot_agent.planning import fields as fields_mod
from tests.robot_agent.planning.grids import dense_clear, random_boxes


def _map(seed: int = 0) -> GridMap:
    return GridMap(random_boxes(np.random.default_rng(seed)), 0.1, -7.0, 3.0)


def _pairs(p: Planner, rng, n: int):
    free = np.argwhere(~p.static_blocked)
    for _ in range(n):
        yield tuple(p.map.center_of(*free[i]) for i in rng.integers(len(free), size=2))


@pytest.mark.parametrize("seed", range(3))
def test_estimate_is_optimal_and_collision_free_both_ways(seed):
    p = Planner(_map(seed), robot_radius=0.2, margin=0.1)
    rng = np.random.default_rng(seed)
    compared = 0
    for a, b in _pairs(p, rng, 12):
        exact = p.plan(a, b, dynamic=False)
        est = p.estimate(a, b)  # the field of b, or of a walked backwards once a's field exists
        back = p.estimate(b, a)
        if exact is None:
            assert est is None and back is None
            continue
        compared += 1
        for plan, ends in ((est, (a, b)), (back, (b, a))):
            assert plan.waypoints[0] == ends[0] and plan.waypoints[-1] == ends[1]
            assert plan.grid_length == pytest.approx(exact.grid_length, abs=1e-6)
            assert dense_clear(p.static_blocked, 0.1, plan.waypoints, (-7.0, 3.0))
            assert plan.d <= plan.grid_length + 0.1 * math.sqrt(2)
        # As short as the search's smoothed path, give or take a cell's detour.
        assert est.d == pytest.approx(exact.d, abs=0.5)
    assert compared >= 6


def test_ties_break_towards_the_line_of_sight():
    """In open space every staircase is optimal; the field keeps the one along the straight line."""
    p = Planner(GridMap(np.zeros((80, 80), dtype=bool), 0.1), robot_radius=0.0, margin=0.0)
    for goal in ((7.5, 1.05), (1.05, 7.5), (7.5, 7.45), (4.05, 6.55)):
        plan = p.estimate((1.05, 1.05), goal)
        assert plan.np == 1, plan.waypoints
        assert plan.d == pytest.approx(math.dist((1.05, 1.05), goal))


def test_robots_share_fields_through_a_directory(tmp_path):
    first = Planner(_map(1), robot_radius=0.2, margin=0.1, field_dir=str(tmp_path))
    second = Planner(_map(1), robot_radius=0.2, margin=0.1, field_dir=str(tmp_path))
    other_map = Planner(_map(2), robot_radius=0.2, margin=0.1, field_dir=str(tmp_path))
    a, b = (1.0, 5.0), (5.5, 13.0)
    first.prefetch([b])
    assert first.field_cache.computed == 1 and len(list(tmp_path.glob("*.field"))) == 1
    mine, theirs = first.estimate(a, b), second.estimate(a, b)
    assert second.field_cache.computed == 0 and second.field_cache.loaded == 1
    assert theirs == mine
    other_map.estimate(a, b)  # another map hashes to another file: never mixed up
    assert other_map.field_cache.computed == 1 and len(list(tmp_path.glob("*.field"))) == 2


def test_a_bad_file_or_a_dead_robots_lock_is_not_trusted(tmp_path, monkeypatch):
    monkeypatch.setattr(fields_mod, "WAIT_S", 0.2)
    ref = Planner(_map(3), robot_radius=0.2, margin=0.1)
    p = Planner(_map(3), robot_radius=0.2, margin=0.1, field_dir=str(tmp_path))
    a, b = (1.0, 5.0), (5.5, 13.0)
    cell = p._snap(p._static, b)
    path = p.field_cache._path(cell)
    path.write_bytes(b"\x00" * 100)  # truncated: ignored
    path.with_suffix(".lock").touch()  # a robot that died while computing it
    assert p.estimate(a, b) == ref.estimate(a, b)
    assert p.field_cache.computed == 1
