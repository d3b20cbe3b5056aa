"""The vectorised grid search returns optimal 8-connected paths (checked against a heapq Dijkstra)."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from robot_agent.planning.search import SearchGrid

MOVES = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]


def _move_ok(free: np.ndarray, r: int, c: int, dr: int, dc: int) -> bool:
    h, w = free.shape

    def f(a: int, b: int) -> bool:
        return 0 <= a < h and 0 <= b < w and bool(free[a, b])

    if not (f(r, c) and f(r + dr, c + dc)):
        return False
    return not (dr and dc) or (f(r + dr, c) and f(r, c + dc))


def brute_dijkstra(free: np.ndarray, start: tuple[int, int]) -> dict[tuple[int, int], float]:
    """Textbook Dijkstra over cells, for reference."""
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        for dr, dc in MOVES:
            if _move_ok(free, r, c, dr, dc):
                nd = d + (math.sqrt(2) if dr and dc else 1.0)
                if nd < dist.get((r + dr, c + dc), math.inf):
                    dist[(r + dr, c + dc)] = nd
                    heapq.heappush(heap, (nd, (r + dr, c + dc)))
    return dist


def _check_path(free: np.ndarray, cells: list[tuple[int, int]]) -> float:
    total = 0.0
    for (r0, c0), (r1, c1) in itertools.pairwise(cells):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1, "path must move between neighbouring cells"
        assert _move_ok(free, r0, c0, dr, dc), f"illegal move {(r0, c0)} -> {(r1, c1)}"
        total += math.sqrt(2) if dr and dc else 1.0
    return total


@pytest.mark.parametrize("focus", [0.0, 0.6, 0.95])
@pytest.mark.parametrize("seed", range(30))
def test_shortest_path_matches_brute_force(seed, focus):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(5, 25, size=2)
    free = rng.random((h, w)) > rng.uniform(0.1, 0.45)
    cells = np.argwhere(free)
    if len(cells) < 2:
        pytest.skip("degenerate grid")
    grid = SearchGrid(free)
    ref_from = {}
    for _ in range(5):
        a, b = (tuple(int(v) for v in cells[i]) for i in rng.integers(len(cells), size=2))
        ref = ref_from.setdefault(a, brute_dijkstra(free, a))
        got = grid.shortest_path(a, b, focus=focus)
        if b not in ref:
            assert got is None
            continue
        assert got is not None
        length, path = got
        assert length == pytest.approx(ref[b], abs=1e-9)
        assert path[0] == a and path[-1] == b
        assert _check_path(free, path) == pytest.approx(length, abs=1e-9)


def test_known_grid_wall_with_gap():
    # 7 x 7 open grid with a wall on column 3 except a gap at row 6 (the top row).
    free = np.ones((7, 7), dtype=bool)
    free[0:6, 3] = False
    grid = SearchGrid(free)
    length, path = grid.shortest_path((0, 0), (0, 6))
    # By hand: (0,0) -> (6,2) is 4 straight + 2 diagonal steps (4 + 2 sqrt2); the wall's end at (5,3)
    # forbids cutting the corner, so cross (6,2) -> (6,4) straight (2); then (6,4) -> (0,6) mirrors the first leg.
    assert length == pytest.approx(10 + 4 * math.sqrt(2))
    assert (6, 3) in path
    assert _check_path(free, path) == pytest.approx(length)


def test_straight_and_diagonal_costs():
    grid = SearchGrid(np.ones((10, 10), dtype=bool))
    assert grid.shortest_path((0, 0), (0, 9))[0] == pytest.approx(9)
    assert grid.shortest_path((0, 0), (9, 9))[0] == pytest.approx(9 * math.sqrt(2))
    assert grid.shortest_path((0, 0), (3, 9))[0] == pytest.approx(6 + 3 * math.sqrt(2))
    assert grid.shortest_path((4, 4), (4, 4)) == (0.0, [(4, 4)])


def test_focus_must_be_below_one():
    with pytest.raises(ValueError, match="focus"):
        SearchGrid(np.ones((3, 3), dtype=bool)).shortest_path((0, 0), (2, 2), focus=1.0)


def test_no_corner_cutting():
    free = np.ones((2, 2), dtype=bool)
    free[0, 1] = False
    free[1, 0] = False
    assert SearchGrid(free).shortest_path((0, 0), (1, 1)) is None


def test_unreachable_and_blocked_endpoints():
    free = np.ones((9, 9), dtype=bool)
    free[:, 4] = False
    grid = SearchGrid(free)
    assert grid.shortest_path((0, 0), (0, 8)) is None
    assert grid.shortest_path((0, 4), (0, 0)) is None
    assert grid.shortest_path((0, 0), (20, 0)) is None


@pytest.mark.parametrize("seed", range(5))
def test_distance_field_matches_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    free = rng.random((15, 18)) > 0.3
    src = tuple(int(v) for v in np.argwhere(free)[0])
    grid = SearchGrid(free)
    dist, parent = grid.distance_field(src)
    ref = brute_dijkstra(free, src)
    for r in range(15):
        for c in range(18):
            expected = ref.get((r, c), math.inf)
            assert dist[grid.index(r, c)] == pytest.approx(expected, abs=1e-9)
            if expected < math.inf:
                path = grid.path_from_field(parent, (r, c))
                assert path[-1] == src
                assert _check_path(free, path) == pytest.approx(expected, abs=1e-9)
