"""report.md: the measured figures side by side with what the dissertation's chapter 4 reports."""

from __future__ import annotations

import math
from pathlib import Path


def _f(v, nd=2) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def write_report(path: Path, cfg, head, curves, retrained, preds, runs, alloc) -> None:
    L: list[str] = []
    add = L.append
    add("# btfleet experiment paper: the seed's chapter 4, and allocation quality\n")
    add(
        f"Command: `{cfg.command}`  \nGrid NR = {cfg.robots}, NT = {cfg.tasks_per_robot}, repeats {cfg.repeats}, "
        f"seed {cfg.seed}; map `paper` (50 m x 50 m), 2 stations, lockstep. Wall time {head['wall_s']:.0f} s. "
        f"Tasks completed: {head['tasks_completed']}/{head['tasks_total']} over all runs.\n"
    )
    _training(add, curves, retrained)
    _predictions(add, head, preds)
    _totals(add, cfg, runs)
    _allocation(add, head, alloc)
    _differences(add, cfg, alloc, runs)
    path.write_text("\n".join(L) + "\n")


def _training(add, curves, retrained) -> None:
    """Figures 29 and 30, and the retrained copies."""
    add("## Training curves (Figures 29, 30)\n")
    add("| curve | repeats | epochs to stop (per repeat) | reached 96 % | final mean test accuracy | seed |")
    add("| --- | --- | --- | --- | --- | --- |")
    seed_says = {
        "synthetic/default": "96 % target reached (Fig 29, mean of 100 runs)",
        "synthetic/paper": "96 % reported for the linear net",
        "simulation/default": "target reached on simulation data (Fig 30)",
    }
    for c in curves:
        add(
            f"| {c.name} | {len(c.reached)} | {c.epochs_to_target} | {sum(c.reached)}/{len(c.reached)} | "
            f"{100 * c.test_accuracy[-1]:.1f} % | {seed_says.get(c.name, '')} |"
        )
    add("\n![Fig 29](figures/fig29_training_synthetic.png)\n![Fig 30](figures/fig30_training_simulation.png)\n")
    add(
        "The paper arch (4-20-20-2, linear) cannot fit dT = d/(60 V) to 5 % (docs/cid.md), so its curve is capped. "
        "Retraining rows are few and noisy (real runs), so the 96 % target on them is rarely met; the curve stops at "
        "the epoch cap.\n"
    )
    add("Retrained copies (each robot's pass-1 rows, empty legs and task legs; MAE over those rows, in-sample):\n")
    add("| robot | rows | epochs | test accuracy | MAE dT before -> after (min) | MAE dB before -> after (%) |")
    add("| --- | --- | --- | --- | --- | --- |")
    for r in retrained:
        b, a = getattr(r, "mae_before", (math.nan,) * 2), getattr(r, "mae_after", (math.nan,) * 2)
        add(
            f"| {r.robot} | {r.rows} | {r.epochs} | {100 * r.test_accuracy:.0f} % | {b[0]:.3f} -> {a[0]:.3f} | "
            f"{b[1]:.3f} -> {a[1]:.3f} |"
        )
    add("")


def _predictions(add, head, preds) -> None:
    """Figures 31-36: predicted against actual time and battery."""
    add("## Predictions vs actual (Figures 31-36)\n")
    add(
        "| CID | mean abs time error (min) | mean abs battery error (%) | mean predicted/actual time | "
        "mean predicted/actual battery | seed |"
    )
    add("| --- | --- | --- | --- | --- | --- |")
    seed_pred = {
        "synthetic": "time ~2x off; battery under-predicted, real drain up to 10x the prediction (Fig 32)",
        "learned": 'errors "very small"',
        "paper": "(not reported separately)",
    }
    ratios = {}
    for conf in ("synthetic", "learned", "paper"):
        ps = [p for p in preds if p["config"] == conf]
        rt = [p["dT_pred_min"] / p["dT_actual_min"] for p in ps if p["dT_actual_min"] > 0]
        rb = [p["dB_pred_pct"] / p["dB_actual_pct"] for p in ps if p["dB_actual_pct"] > 0]
        ratios[conf] = sum(rb) / len(rb) if rb else math.nan
        add(
            f"| {conf} | {_f(head['mae'][conf]['dT_min'], 3)} | {_f(head['mae'][conf]['dB_pct'], 3)} | "
            f"{_f(sum(rt) / len(rt) if rt else math.nan)} | {_f(ratios[conf])} | "
            f"{seed_pred[conf]} |"
        )
    add("")
    add(_battery_direction(ratios["synthetic"]) + "\n")
    for n, name in (
        (31, "time_error_synthetic"),
        (32, "battery_error_synthetic"),
        (33, "time_error_learned"),
        (34, "battery_error_learned"),
        (35, "time_abs_error"),
        (36, "battery_abs_error"),
    ):
        add(f"![Fig {n}](figures/fig{n}_{name}.png)")


def _battery_direction(ratio: float) -> str:
    """Figure 32's reading: the seed's synthetic CID under-predicts the battery; does ours?"""
    if math.isnan(ratio):
        return "Figure 32 (battery, synthetic CID): no completed task to compare."
    if ratio > 1:
        return (
            f"Figure 32 (battery, synthetic CID): **opposite of the seed.** btfleet's synthetic CID over-predicts "
            f"the battery (predicted/actual {ratio:.2f}); the seed's under-predicts it (real drain up to 10x the "
            "prediction). The default profile trains on the seed's words (dB = 5 x dT); its formula as written "
            "(dB = dT x 0.05, the seed profile) under-predicts in this world too (docs/profiles.md)."
        )
    return (
        f"Figure 32 (battery, synthetic CID): under-predicted as in the seed (predicted/actual {ratio:.2f}; the "
        "seed: real drain up to 10x the prediction)."
    )


def _totals(add, cfg, runs) -> None:
    """Figures 37-40: makespan and distance over NR and NT."""
    add("\n## Totals over NR and NT (Figures 37-40)\n")
    add(
        "| NR | NT | synthetic makespan s | learned makespan s | paper makespan s | synthetic distance m | "
        "learned distance m | paper distance m |"
    )
    add("| --- | --- | --- | --- | --- | --- | --- | --- |")
    by = {(r["config"], r["robots"], r["tasks_per_robot"]): r for r in runs}
    for nr in cfg.robots:
        for nt in cfg.tasks_per_robot:
            g = [by.get((c, nr, nt), {}) for c in ("synthetic", "learned", "paper")]
            add(
                f"| {nr} | {nt} | "
                + " | ".join(_f(x.get("makespan_s"), 0) for x in g)
                + " | "
                + " | ".join(_f(x.get("distance_m"), 0) for x in g)
                + " |"
            )
    add(
        "\nThe seed: time grows faster than distance with NR (more robots, more detours); after retraining, "
        "time and distance improve, distance most.\n"
    )
    for n, name in ((37, "time_synthetic"), (38, "distance_synthetic"), (39, "time_learned"), (40, "distance_learned")):
        add(f"![Fig {n}](figures/fig{n}_total_{name}.png)")


def _allocation(add, head, alloc) -> None:
    """Allocation quality against the optimum, per method and per cell."""
    add("\n## Allocation quality (not in the seed)\n")
    add(
        "Path model: static-map shortest paths from each robot's start through its tasks (open routes); times are "
        "route lengths over the effective speed measured on task legs. (a) is Hungarian (exact) with one task per "
        "robot, else OR-tools routing with a time limit (gap to an assignment-relaxation lower bound shown). "
        "(c) and (d) are scored twice: the allocation they made, in the path model, and as measured in the "
        "simulation (odometer incl. returns to stations and detours; makespan incl. auction latency).\n"
    )
    add("| method | mean distance / (a) | mean makespan / (a) |")
    add("| --- | --- | --- |")
    for m, v in head["ratios"].items():
        add(f"| {m} | {_f(v['distance'])} | {_f(v['makespan'])} |")
    common = head.get("ratios_common_cells")
    if common:
        add(
            f"\nOn the cells where every configuration finished every task ({common['cells']}), a like-for-like "
            "comparison of (c) and (d):\n"
        )
        add("| method | mean distance / (a) | mean makespan / (a) |")
        add("| --- | --- | --- |")
        for m, v in common.items():
            if m != "cells":
                add(f"| {m} | {_f(v['distance'])} | {_f(v['makespan'])} |")
    add("\nPer cell:\n")
    add("| NR | NT | method | distance m | makespan s | dist / (a) | makespan / (a) | (a) gap to bound |")
    add("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in alloc:
        add(
            f"| {r['robots']} | {r['tasks_per_robot']} | {r['method']} | {_f(r['distance_m'], 1)} | "
            f"{_f(r['makespan_s'], 0)} | {_f(r['distance_ratio'])} | {_f(r['makespan_ratio'])} | "
            f"{_f(100 * r['opt_distance_gap'], 1) + ' %' if not math.isnan(r['opt_distance_gap']) else '-'} |"
        )
    add("\n![allocation](figures/allocation_ratios.png)\n")


def _differences(add, cfg, alloc, runs) -> None:
    """Where (d) differs from (a), and the runs that did not finish."""
    add("### Where (d) differs from (a): the data\n")
    add(
        "Routes are task indices per robot (robot order r1, r2, ...). Overhead = odometer / path-model distance of "
        "the allocation (detours around obstacles and robots, returns to a station, transfers).\n"
    )
    add("| NR | NT | (a) routes | (d) routes | (d) dist / (a) | transfers | help calls | overhead |")
    add("| --- | --- | --- | --- | --- | --- | --- | --- |")
    by = {(r["config"], r["robots"], r["tasks_per_robot"]): r for r in runs}
    cell = {(r["robots"], r["tasks_per_robot"], r["method"]): r for r in alloc}
    for nr in cfg.robots:
        for nt in cfg.tasks_per_robot:
            a, d = cell.get((nr, nt, "(a) optimal")), cell.get((nr, nt, "(d) default learned"))
            m = cell.get((nr, nt, "(d) default learned measured"))
            run = by.get(("learned", nr, nt), {})
            if not (a and d and m):
                continue
            over = m["distance_m"] / d["distance_m"] if d["distance_m"] else math.nan
            add(
                f"| {nr} | {nt} | {a['routes']} | {d['routes']} | {_f(d['distance_ratio'])} | "
                f"{run.get('transferred', '-')} | {run.get('help_calls', '-')} | {_f(over)} |"
            )
    lost = [r for r in runs if r["completed"] != r["tasks"]]
    if lost:
        add(
            "\nRuns that did not finish every task (their ratios are left out of the means): "
            + ", ".join(
                f"{r['config']} {r['robots']}x{r['tasks_per_robot']} ({r['completed']}/{r['tasks']})" for r in lost
            )
            + "\n"
        )
    add("Tables: `training_curves.csv`, `predictions.csv`, `runs.csv`, `allocation.csv`; raw runs under `runs/`.\n")
