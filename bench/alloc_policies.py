"""How close can an auction get to the optimum? Auction and insertion heuristics in the path model.

For each cell (NR robots, NT tasks each) and seed, the layout is the one ``btfleet run --robots NR
--tasks-per-robot NT --seed S`` would use (same generator, same map). On its static-map path lengths this
scores, against the two plans of (a) (OR-tools: least total distance, least makespan):

- ``auction model, queue K``: one task at a time to the robot that would finish it first, with a queue
  of K behind the task under way (btfleet's robots queue 1); ``re-auction``: queued tasks go back to
  auction whenever a robot frees. These idealize the fleet: no messages, no conflicts between rounds.
- ``insertion``: each task inserted at its best place in some robot's whole route, all tasks known.
- the (a) plans themselves: the distance-optimal plan's makespan and the makespan-optimal plan's
  distance, which show how far apart the two goals (1.10x distance, 1.15x makespan) pull.

It runs no fleet: seconds per cell (OR-tools ``--vrp-s`` twice). Prints one line per cell and the means
over cells of 10-25 tasks and over all; the last line is JSON.

Usage: ``python bench/alloc_policies.py [--cells 3x3,4x4,5x5] [--seeds 1,2,3] [--vrp-s 2]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fleet.experiments import baselines  # noqa: E402
from fleet.run import generate, scenario  # noqa: E402
from robot_agent.planning import Planner  # noqa: E402
from world_server.grid import to_occupancy_grid  # noqa: E402
from world_server.maps import load_map  # noqa: E402


def policies(inst: baselines.Instance) -> list[baselines.Plan]:
    return [
        baselines.auction_model(inst, 1),
        baselines.auction_model(inst, 99),
        baselines.auction_model(inst, 1, reauction=True),
        baselines.insertion(inst, "sum"),
        baselines.insertion(inst, "max"),
        baselines.greedy(inst),
    ]


def instance(planner: Planner, grid, nr: int, nt: int, seed: int) -> baselines.Instance:
    sc = scenario.with_overrides(scenario.load(None), robots=nr, tasks_per_robot=nt, seed=seed)
    lay = generate.layout(sc, grid)
    doc = {
        "robots": [{"id": r.id, "start": list(r.start)} for r in lay.robots],
        "tasks": [{"start": list(t.start), "goal": list(t.goal)} for t in lay.tasks],
    }
    return baselines.build_instance(planner, doc)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", default="3x3,3x4,3x5,4x3,4x4,4x5,5x3,5x4,5x5")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--vrp-s", type=float, default=2.0)
    ap.add_argument("--smoke", action="store_true", help="one small cell, one seed: a check that it runs")
    a = ap.parse_args()
    if a.smoke:
        a.cells, a.seeds, a.vrp_s = "2x2", "1", 0.5
    grid = to_occupancy_grid(load_map("paper"))
    planner = Planner.from_occupancy_grid(grid, robot_radius=0.25, margin=0.1)
    ratios: dict[str, list[tuple[int, float, float]]] = {}
    for cell in a.cells.split(","):
        nr, nt = (int(v) for v in cell.split("x"))
        for seed in (int(s) for s in a.seeds.split(",")):
            inst = instance(planner, grid, nr, nt, seed)
            opt = baselines.optimal(inst, a.vrp_s)
            best_d = min(p.distance_m for p in opt)
            best_m = min(p.makespan_m for p in opt)
            names = {"optimal": "(a) least distance", "optimal-makespan": "(a) least makespan"}
            parts = []
            for p in [*opt, *policies(inst)]:
                name = names.get(p.method, p.method)
                dr, mr = p.distance_m / best_d, p.makespan_m / best_m
                ratios.setdefault(name, []).append((nr * nt, dr, mr))
                parts.append(f"{name} {dr:.2f}/{mr:.2f}")
            print(f"{cell} seed {seed}: " + "; ".join(parts), flush=True)
    out = {"cells": a.cells, "seeds": a.seeds, "vrp_s": a.vrp_s, "ratios": {}}
    print("\nmean distance / makespan ratio to the better (a) plan of each: cells of 10-25 tasks | all cells")
    for name, rows in ratios.items():
        big = [(d, m) for n, d, m in rows if n >= 10]
        mean = {
            "large": [_mean([d for d, _ in big]), _mean([m for _, m in big])],
            "all": [_mean([d for _, d, _ in rows]), _mean([m for _, _, m in rows])],
        }
        out["ratios"][name] = mean
        (ld, lm), (ad, am) = mean["large"], mean["all"]
        print(f"  {name:36s} {ld:.3f} / {lm:.3f} | {ad:.3f} / {am:.3f}")
    print(json.dumps(out))


def _mean(values: list[float]) -> float:
    return round(sum(values) / len(values), 3) if values else math.nan


if __name__ == "__main__":
    main()
