"""The centralized baselines against brute force on small instances (Euclidean costs, no fleet needed)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fleet.experiments import baselines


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


def _line() -> baselines.Instance:
    """Two robots at x=0 and x=10 on a line; tasks are 1 m legs at x = 1, 2 and 9 (start x, goal x+1)."""
    xs, starts = [1.0, 2.0, 9.0], [0.0, 10.0]
    tasks = [((x, 0.0), (x + 1, 0.0)) for x in xs]
    reach = np.array([[abs(s - x) for x in xs] for s in starts])
    link = np.array([[0.0 if i == j else abs(a + 1 - b) for j, b in enumerate(xs)] for i, a in enumerate(xs)])
    return baselines.Instance(["r1", "r2"], [(s, 0.0) for s in starts], tasks, reach, link, np.ones(3))


def test_auction_model_awards_who_finishes_first_and_respects_the_queue():
    inst = _line()
    # r1 finishes x=1 at 2 m and chains x=2 to 3 m; r2 takes x=9 at 2 m.
    assert baselines.auction_model(inst, queue=1).routes == [[0, 1], [2]]
    # Without a queue r1 cannot take x=2 before it is done with x=1 (at 2 m): r2 finishes x=9 at 2 m,
    # then x=2 by r1 at 3 m is still sooner than by r2 from x=10 (2 + 8 + 1).
    assert baselines.auction_model(inst, queue=0).routes == [[0, 1], [2]]
    plan = baselines.auction_model(inst, queue=1, reauction=True)
    assert sorted(j for r in plan.routes for j in r) == [0, 1, 2]


def test_insertion_minds_its_objective():
    inst = _line()
    by_sum = baselines.insertion(inst, "sum")
    by_max = baselines.insertion(inst, "max")
    assert by_sum.distance_m <= by_max.distance_m + 1e-9
    assert by_max.makespan_m <= by_sum.makespan_m + 1e-9
    assert by_sum.routes == [[0, 1], [2]] and by_sum.distance_m == 5.0
    with pytest.raises(ValueError, match="objective must be"):
        baselines.insertion(inst, "mean")


@pytest.mark.parametrize("seed", range(3))
def test_the_models_assign_every_task_once_and_do_not_beat_the_optimum(seed):
    inst = _instance(2, 4, seed)
    opt_d, opt_m = _brute(inst)
    for plan in (
        baselines.auction_model(inst, 1),
        baselines.auction_model(inst, 9),
        baselines.auction_model(inst, 1, reauction=True),
        baselines.insertion(inst, "sum"),
        baselines.insertion(inst, "max"),
    ):
        assert sorted(j for r in plan.routes for j in r) == list(range(4)), plan.method
        assert plan.distance_m >= opt_d - 1e-6 and plan.makespan_m >= opt_m - 1e-6, plan.method
