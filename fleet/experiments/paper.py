"""`btfleet experiment paper`: the dissertation's chapter 4 on btfleet's simulator, and allocation quality vs optimum.

Steps: synthetic training curves (Fig 29); pass 1 of the NR x NT grid with the synthetic-only CID (default
arch, collecting rows) and with the dissertation's paper arch (c); retraining copies of each robot's CID on its pass-1
rows (Fig 30); pass 2 from the learned CIDs (`--cid-from`, (d)); tables, figures 31-40, allocation quality
against (a) the centralized optimum and (b) greedy; report.md.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fleet.experiments import baselines, figures, tables
from fleet.experiments.curves import Curve, synthetic_curves
from fleet.experiments.retrain import retrain_fleet
from fleet.experiments.runs import RunSpec, run_all
from protocol.messages import OccupancyGrid


@dataclass
class Config:
    out: Path
    robots: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5])
    tasks_per_robot: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5])
    repeats: int = 5
    seed: int = 1
    jobs: int = 3
    synthetic_epochs: int = 50  # default arch (reaches 96 % in a few)
    paper_epochs: int = 30  # the paper arch never reaches 96 %: cap it
    retrain_epochs: int = 100
    vrp_time_limit_s: float = 5.0
    command: str = ""
    resume: bool = False

    sim_cap: tuple[float, float] = (400.0, 300.0)  # simulated seconds: base + per task per robot

    def sim_time_limit(self, nt: int) -> float:
        """Simulated seconds a run may take: ample for NT tasks a robot (each ~150 s here), so a fleet stuck
        re-auctioning a task it cannot finish (the paper arch) stops instead of burning wall time."""
        return self.sim_cap[0] + self.sim_cap[1] * nt

    @classmethod
    def quick(cls, out: Path, seed: int = 1) -> Config:
        return cls(
            out,
            [1, 2],
            [1, 2],
            repeats=2,
            seed=seed,
            jobs=6,
            sim_cap=(300.0, 175.0),
            synthetic_epochs=20,
            paper_epochs=3,
            retrain_epochs=60,
            vrp_time_limit_s=1.0,
        )


def run(cfg: Config, load_map: Callable[[], OccupancyGrid], console=None) -> dict:
    """Everything; returns the headline figures (also in ``out/headline.json``)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    out = cfg.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    cells = [(nr, nt) for nr in cfg.robots for nt in cfg.tasks_per_robot]
    n_steps = 2 + 3 * len(cells) + 1
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
    ) as bar:
        job = bar.add_task("synthetic training curves", total=n_steps)
        curves = [synthetic_curves("default", cfg.repeats, cfg.seed, cfg.synthetic_epochs)]
        bar.advance(job)
        curves.append(synthetic_curves("paper", cfg.repeats, cfg.seed, cfg.paper_epochs))
        bar.advance(job)

        def done(res):
            bar.update(job, description=f"done {res.spec.label} (exit {res.returncode})")
            bar.advance(job)

        runs_dir = out / "runs"
        pass1 = [
            RunSpec(
                conf,
                nr,
                nt,
                cfg.seed,
                runs_dir / f"{conf}-{nr}x{nt}",
                cid_arch=arch,
                sim_time_limit_s=cfg.sim_time_limit(nt),
            )
            for conf, arch in (("synthetic", "default"), ("paper", "paper"))
            for nr, nt in cells
        ]
        bar.update(job, description=f"pass 1: {len(pass1)} runs, {cfg.jobs} at a time")
        res1 = run_all(pass1, cfg.jobs, done, reuse=cfg.resume)
        bar.update(job, description="retraining each robot's CID on its pass-1 rows")
        syn_dirs = [r.spec.results for r in res1 if r.spec.config == "synthetic" and r.summary]
        if cfg.resume and (out / "learned").exists():
            import shutil

            shutil.rmtree(out / "learned")
        retrained, retrain_curve = retrain_fleet(
            syn_dirs,
            [f"r{k}" for k in range(1, max(cfg.robots) + 1)],
            out / "learned",
            arch="default",
            seed=cfg.seed,
            repeats=cfg.repeats,
            max_epochs=cfg.retrain_epochs,
        )
        curves.append(retrain_curve)
        bar.advance(job)
        pass2 = [
            RunSpec(
                "learned",
                nr,
                nt,
                cfg.seed,
                runs_dir / f"learned-{nr}x{nt}",
                cid_from=out / "learned",
                sim_time_limit_s=cfg.sim_time_limit(nt),
            )
            for nr, nt in cells
        ]
        bar.update(job, description=f"pass 2: {len(pass2)} runs from the learned CIDs")
        res2 = run_all(pass2, cfg.jobs, done, reuse=cfg.resume)
    results = res1 + res2
    failed = [r for r in results if r.summary is None]
    if failed:
        raise RuntimeError("; ".join(f"{r.spec.label}: {r.error}" for r in failed))
    return _analyse(cfg, curves, retrained, results, load_map, time.monotonic() - t0)


def _analyse(cfg: Config, curves: list[Curve], retrained, results, load_map, wall_s: float) -> dict:
    out = cfg.out
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    preds, runs = [], []
    for r in results:
        s = r.spec
        preds += tables.prediction_rows(s.config, s.robots, s.tasks_per_robot, r.summary)
        runs.append(tables.run_row(s.config, s.robots, s.tasks_per_robot, r.returncode, r.summary))
    curve_rows = [row for c in curves for row in c.rows()]
    tables.write_csv(out / "training_curves.csv", curve_rows)
    tables.write_csv(out / "predictions.csv", preds)
    tables.write_csv(out / "runs.csv", runs)
    alloc = _allocation(cfg, results, load_map)
    tables.write_csv(out / "allocation.csv", alloc)
    _figures(figdir, curves, preds, runs, alloc)
    head = _headline(cfg, curves, retrained, preds, runs, alloc, wall_s)
    (out / "headline.json").write_text(json.dumps(head, indent=1))
    from fleet.experiments.report import write_report

    write_report(out / "report.md", cfg, head, curves, retrained, preds, runs, alloc)
    return head


def _allocation(cfg: Config, results, load_map) -> list[dict]:
    from robot_agent.planning import Planner

    planner = Planner.from_occupancy_grid(load_map(), robot_radius=0.25, margin=0.1)
    by = {(r.spec.config, r.spec.robots, r.spec.tasks_per_robot): r for r in results}
    # one effective speed for the path model: task legs driven over their measured durations (all runs)
    d = sum(p["distance_m"] for r in results for p in r.summary.get("predictions", []))
    t = sum(60 * p["dT_actual_min"] for r in results for p in r.summary.get("predictions", []))
    v_eff = d / t if t > 0 else 0.5
    rows = []
    for nr in cfg.robots:
        for nt in cfg.tasks_per_robot:
            base = by[("synthetic", nr, nt)]
            layout = json.loads((base.spec.results / "layout.json").read_text())
            inst = baselines.build_instance(planner, layout)
            opt = baselines.optimal(inst, cfg.vrp_time_limit_s)
            best = (nr, nt, opt[0], opt[1], v_eff)
            plans = [*opt, baselines.greedy(inst)]
            for conf, label in (
                ("paper", "(c) paper synthetic"),
                ("synthetic", "default synthetic"),
                ("learned", "(d) default learned"),
            ):
                plan, row = _measured(by[(conf, nr, nt)], label, inst, layout, best)
                plans.append(plan)
                rows.append(row)
            rows += [_modelled(p, best) for p in plans]
    return rows


def _measured(r, label: str, inst, layout: dict, best: tuple):
    """The plan a run's fleet drove (path model) and the row of what it measured."""
    lay = json.loads((r.spec.results / "layout.json").read_text())
    starts = [[x["start"] for x in ly["robots"]] for ly in (lay, layout)]
    if lay["tasks"] != layout["tasks"] or starts[0] != starts[1]:
        raise RuntimeError(f"{r.spec.label}: its layout differs from the synthetic run's")
    routes = baselines.fleet_routes(inst, r.summary, tables.task_index(r.spec.results))
    p = baselines.scored(inst, label, routes)
    tasks = r.summary["tasks"]
    if tasks["completed"] != tasks["total"]:
        note = f"incomplete: {tasks['completed']}/{tasks['total']} tasks"
        p = baselines.Plan(p.method, p.routes, math.nan, math.nan, note=note)
    makespan = r.summary.get("makespan_s") or math.nan
    row = _row(*best[:2], label + " measured", r.summary["distance_m"]["total"], makespan, *best[2:], measured=True,
               completed=tasks["completed"], total=tasks["total"], transferred=tasks["transferred"])  # fmt: skip
    return p, row


def _modelled(p, best: tuple) -> dict:
    """The row of one plan under the path model (optimal, greedy, or what a run drove)."""
    name = {"optimal": "(a) optimal", "optimal-makespan": "(a) optimal makespan", "greedy": "(b) greedy"}
    v_eff = best[4]
    bounds = {"bound_d": p.bound_distance_m, "bound_m": p.bound_makespan_m / v_eff}
    return _row(*best[:2], name.get(p.method, p.method), p.distance_m, p.makespan_m / v_eff, *best[2:],
                routes=p.routes, note=p.note, **bounds)  # fmt: skip


def _row(
    nr,
    nt,
    method,
    dist,
    makespan_s,
    best_d,
    best_m,
    v_eff,
    *,
    measured=False,
    routes=None,
    note="",
    bound_d=math.nan,
    bound_m=math.nan,
    completed=None,
    total=None,
    transferred=None,
) -> dict:
    opt_s = best_m.makespan_m / v_eff
    complete = completed is None or completed == total
    return {
        "robots": nr,
        "tasks_per_robot": nt,
        "method": method,
        "source": "simulation (odometer, last completion)" if measured else "path model",
        "distance_m": dist,
        "makespan_s": makespan_s,
        # a run that lost tasks did less work: its ratios would flatter it, so they are left out
        "distance_ratio": dist / best_d.distance_m if best_d.distance_m and complete else math.nan,
        "makespan_ratio": makespan_s / opt_s if opt_s and complete else math.nan,
        "opt_distance_gap": (best_d.distance_m - bound_d) / best_d.distance_m if best_d.distance_m else math.nan,
        "bound_distance_m": bound_d,
        "bound_makespan_s": bound_m,
        "completed": completed,
        "tasks": total,
        "transferred": transferred,
        "v_eff_mps": v_eff,
        "routes": json.dumps(routes) if routes is not None else "",
        "note": note,
    }


def _figures(figdir: Path, curves, preds, runs, alloc) -> None:
    def cur(c):
        return {"name": c.name, "rows": c.rows()}

    figures.training_curves(
        figdir / "fig29_training_synthetic.png",
        "Fig 29: training on synthetic data (mean over repeats)",
        [cur(c) for c in curves[:2]],
    )
    figures.training_curves(
        figdir / "fig30_training_simulation.png",
        "Fig 30: retraining on simulation data (mean over robots x repeats)",
        [cur(curves[2])],
    )
    syn = [p for p in preds if p["config"] == "synthetic"]
    lrn = [p for p in preds if p["config"] == "learned"]
    figures.task_errors(
        figdir / "fig31_time_error_synthetic.png", "Fig 31: time, synthetic CID", syn, "dT_error_min", "min"
    )
    figures.task_errors(
        figdir / "fig32_battery_error_synthetic.png", "Fig 32: battery, synthetic CID", syn, "dB_error_pct", "%"
    )
    figures.task_errors(
        figdir / "fig33_time_error_learned.png", "Fig 33: time, learned CID", lrn, "dT_error_min", "min"
    )
    figures.task_errors(
        figdir / "fig34_battery_error_learned.png", "Fig 34: battery, learned CID", lrn, "dB_error_pct", "%"
    )
    confs = ["synthetic", "learned", "paper"]
    figures.abs_errors(
        figdir / "fig35_time_abs_error.png", "Fig 35: |time error| per cell", preds, "dT_error_min", "min", confs
    )
    figures.abs_errors(
        figdir / "fig36_battery_abs_error.png", "Fig 36: |battery error| per cell", preds, "dB_error_pct", "%", confs
    )
    for num, conf, key, label in (
        (37, "synthetic", "makespan_s", "makespan (s)"),
        (38, "synthetic", "distance_m", "total distance (m)"),
        (39, "learned", "makespan_s", "makespan (s)"),
        (40, "learned", "distance_m", "total distance (m)"),
    ):
        what = "time" if key == "makespan_s" else "distance"
        figures.totals(
            figdir / f"fig{num}_total_{what}_{conf}.png",
            f"Fig {num}: total {what}, {conf} CID",
            [r for r in runs if r["config"] == conf],
            key,
            label,
        )
    methods = [
        "(b) greedy",
        "(c) paper synthetic",
        "(d) default learned",
        "(c) paper synthetic measured",
        "(d) default learned measured",
    ]
    figures.ratios(figdir / "allocation_ratios.png", alloc, methods)


def _mean(v):
    v = [x for x in v if x is not None and not math.isnan(x)]
    return float(np.mean(v)) if v else math.nan


def _common(alloc) -> dict:
    """Mean ratios over the cells where every method has a finite ratio (a fair comparison of (c) and (d))."""
    cells = {(r["robots"], r["tasks_per_robot"]) for r in alloc}
    ok = [
        c
        for c in cells
        if all(not math.isnan(r["distance_ratio"]) for r in alloc if (r["robots"], r["tasks_per_robot"]) == c)
    ]
    out = {"cells": sorted(ok)}
    for m in sorted({r["method"] for r in alloc}):
        rows = [r for r in alloc if r["method"] == m and (r["robots"], r["tasks_per_robot"]) in ok]
        out[m] = {
            "distance": _mean([r["distance_ratio"] for r in rows]),
            "makespan": _mean([r["makespan_ratio"] for r in rows]),
        }
    return out


def _headline(cfg, curves, retrained, preds, runs, alloc, wall_s) -> dict:
    def mae(conf, key):
        return _mean([abs(p[key]) for p in preds if p["config"] == conf])

    def ratio(method, key):
        return _mean([r[key] for r in alloc if r["method"] == method])

    return {
        "wall_s": wall_s,
        "grid": {
            "robots": cfg.robots,
            "tasks_per_robot": cfg.tasks_per_robot,
            "repeats": cfg.repeats,
            "seed": cfg.seed,
        },
        "tasks_total": sum(r["tasks"] for r in runs),
        "tasks_completed": sum(r["completed"] for r in runs),
        "mae": {
            c: {"dT_min": mae(c, "dT_error_min"), "dB_pct": mae(c, "dB_error_pct")}
            for c in ("synthetic", "learned", "paper")
        },
        "epochs_to_target": {c.name: c.epochs_to_target for c in curves},
        "reached_target": {c.name: c.reached for c in curves},
        "retrained": [r.__dict__ for r in retrained],
        "ratios_common_cells": _common(alloc),
        "ratios": {
            m: {"distance": ratio(m, "distance_ratio"), "makespan": ratio(m, "makespan_ratio")}
            for m in sorted({r["method"] for r in alloc})
        },
    }
