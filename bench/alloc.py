"""Allocation quality of a few `btfleet run`s, fast: path-model distance and makespan over (a) the optimum.

    PYTHONPATH=$PWD python bench/alloc.py --cells 2x2,3x2,3x3 --out /tmp/alloc [--jobs 2] [--cid-arch default]
    python bench/alloc.py --smoke      # one 1x1 cell in a temporary directory: a check that it runs

Runs each cell (`btfleet run --lockstep --seed S`, synthetic CID unless `--cid-from`), then scores it as
`btfleet experiment paper` does (fleet.experiments.baselines: the fleet's routes in completion order
on static-map path lengths, over the Hungarian / OR-tools optimum). Existing results under --out are
reused (`--fresh` to run again). Prints one line per cell and the means; the experiment itself is the
reference, this is for trying allocation changes quickly. The runs use the checkout ``protocol`` is
imported from (PYTHONPATH), so another checkout on PYTHONPATH gives its baseline.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
from pathlib import Path

from fleet.experiments import tables
from fleet.experiments.runs import RunSpec, run_all


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--smoke", action="store_true", help="one 1x1 cell in a temporary directory")
    ap.add_argument("--cells", default="2x2,3x2,3x3")
    ap.add_argument("--out", type=Path, default=None, help="results directory (required unless --smoke)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cid-arch", default="default")
    ap.add_argument("--cid-from", type=Path, default=None)
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument("--vrp-s", type=float, default=2.0)
    args = ap.parse_args()
    if args.smoke:
        args.cells, args.out, args.fresh, args.vrp_s = "1x1", Path(tempfile.mkdtemp(prefix="alloc-smoke-")), True, 0.5
    elif args.out is None:
        ap.error("--out is required (or --smoke)")
    from fleet.cli.experiment import paper_map
    from fleet.experiments import baselines
    from robot_agent.planning import Planner

    cells = [tuple(int(x) for x in c.split("x")) for c in args.cells.split(",")]
    if args.fresh and args.out.exists():
        shutil.rmtree(args.out)
    specs = [
        RunSpec(
            "bench",
            nr,
            nt,
            args.seed,
            args.out / f"{nr}x{nt}",
            cid_arch=args.cid_arch,
            cid_from=args.cid_from,
            sim_time_limit_s=400 + 300 * nt,
        )
        for nr, nt in cells
    ]
    results = run_all(specs, args.jobs, lambda r: print(f"  ran {r.spec.label}: exit {r.returncode}"), reuse=True)
    planner = Planner.from_occupancy_grid(paper_map(), robot_radius=0.25, margin=0.1)
    ratios = []
    for r in results:
        s = r.summary
        if s is None:
            print(f"{r.spec.label}: no summary ({r.error})")
            continue
        inst = baselines.build_instance(planner, json.loads((r.spec.results / "layout.json").read_text()))
        best_d, best_m = baselines.optimal(inst, args.vrp_s)[:2]
        greedy = baselines.greedy(inst)
        fleet = baselines.scored(inst, "fleet", baselines.fleet_routes(inst, s, tables.task_index(r.spec.results)))
        done = s["tasks"]["completed"] == s["tasks"]["total"]
        dr, mr = fleet.distance_m / best_d.distance_m, fleet.makespan_m / best_m.makespan_m
        if done:
            ratios.append((dr, mr))
        print(
            f"{r.spec.robots}x{r.spec.tasks_per_robot}: tasks {s['tasks']['completed']}/{s['tasks']['total']}"
            f" dist/(a) {dr:.2f} makespan/(a) {mr:.2f} | greedy {greedy.distance_m / best_d.distance_m:.2f}"
            f" {greedy.makespan_m / best_m.makespan_m:.2f} | measured {s['distance_m']['total']:.0f} m"
            f" {s.get('makespan_s') or math.nan:.0f} s, help {s.get('help_calls')},"
            f" wall {s.get('wall_s', math.nan):.0f} s | routes {fleet.routes} opt {best_d.routes}"
        )
    if args.smoke and not ratios:
        raise SystemExit("alloc smoke: the 1x1 cell did not complete")
    n = len(ratios)
    mean_d = round(sum(d for d, _ in ratios) / n, 3) if n else None
    mean_m = round(sum(m for _, m in ratios) / n, 3) if n else None
    if n:
        print(f"mean over {n} complete cells: dist {mean_d:.3f} makespan {mean_m:.3f}")
    print(json.dumps({"bench": "alloc", "cells": args.cells, "complete_cells": n, "distance_over_optimum": mean_d,
                      "makespan_over_optimum": mean_m}))  # fmt: skip


if __name__ == "__main__":
    main()
