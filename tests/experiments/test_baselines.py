"""The centralized baselines against brute force on small instances (Euclidean costs, no fleet needed)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from robot_agent.experiments import baselines


def _instance(n_r: int, n_t: int, seed: int) -> baselines.Instance:
    rng = np.random.default_rng(seed)
    starts = [tuple(p) for p in rng.uniform(0, 50, (n_r, 2))]
    tasks = [
        (tuple(a), tuple(b)) for a, b in zip(rng.uniform(0, 50, (n_t, 2)), rng.uniform(0, 50, (n_t, 2)), strict=True)
    ]

    def d(a, b):
        return float(np.hypot(a[0] - b[0], a[1] - b[1]))

    reach = np.array([[d(s, t[0]) for t in tasks] for s in starts])
    link = np.array([[0.0 if i == j else d(a[1], b[0]) for j, b in enumerate(tasks)] for i, a in enumerate(tasks)])
    leg = np.array([d(*t) for t in tasks])
    return baselines.Instance([f"r{i + 1}" for i in range(n_r)], starts, tasks, reach, link, leg)


def _brute(inst: baselines.Instance) -> tuple[float, float]:
    """Min total distance and min makespan over every ordered split of the tasks among the robots."""
    n_r, n_t = inst.reach.shape
    best_d = best_m = float("inf")
    for perm in itertools.permutations(range(n_t)):
        for cuts in itertools.combinations_with_replacement(range(n_t + 1), n_r - 1):
            bounds = [0, *cuts, n_t]
            routes = [list(perm[bounds[k] : bounds[k + 1]]) for k in range(n_r)]
            lengths = baselines.route_lengths(inst, routes)
            best_d, best_m = min(best_d, sum(lengths)), min(best_m, max(lengths))
    return best_d, best_m


@pytest.mark.parametrize("seed", range(4))
def test_vrp_matches_brute_force_and_bounds_hold(seed):
    inst = _instance(2, 4, seed)
    opt_d, opt_m = _brute(inst)
    dist_plan, span_plan = baselines.vrp(inst, time_limit_s=0.5)
    assert sorted(j for r in dist_plan.routes for j in r) == list(range(4))
    assert dist_plan.distance_m == pytest.approx(opt_d, rel=1e-3)
    assert opt_m - 1e-6 <= span_plan.makespan_m <= 1.01 * opt_m  # a heuristic: within 1 % here
    assert dist_plan.bound_distance_m <= opt_d + 1e-6
    assert dist_plan.bound_makespan_m <= opt_m + 1e-6
    g = baselines.greedy(inst)
    assert g.distance_m >= opt_d - 1e-6 and g.makespan_m >= opt_m - 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_hungarian_is_exact_for_one_task_each(seed):
    inst = _instance(3, 3, seed)
    one_each = [baselines.route_lengths(inst, [[j] for j in perm]) for perm in itertools.permutations(range(3))]
    opt_d, opt_m = min(map(sum, one_each)), min(map(max, one_each))
    best, fast = baselines.hungarian(inst)
    assert best.distance_m == pytest.approx(opt_d) and fast.makespan_m == pytest.approx(opt_m)
    assert all(len(r) == 1 for r in best.routes)
