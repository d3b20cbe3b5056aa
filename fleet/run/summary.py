"""The summary of a finished ``btfleet run`` (``summary.json``): tasks, distances, collisions, messages,
CID predictions, and the wall-clock figures apart (``results.WALL_KEYS``)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fleet.run import generate
from fleet.run.observer import Observer, TaskView
from fleet.run.procs import Crash, log_tail
from fleet.run.scenario import BUILTIN_MAPS, Scenario
from protocol.messages import TaskState

#: ``obstacle`` is split by whether the robot drove or stood (``obstacle_moving`` + ``obstacle_stopped``).
COLLISION_KINDS = ("wall", "robot", "obstacle", "obstacle_moving", "obstacle_stopped")


@dataclass
class WallFigures:
    """What a run measured on the wall clock: its length, start-up times, CPU seconds and peak RSS."""

    wall_s: float = 0.0
    #: Wall seconds from the first simulated step to the stop.
    run_wall_s: float = 0.0
    startup: dict[str, float] = field(default_factory=dict)
    cpu: dict[str, float] = field(default_factory=dict)
    rss: dict[str, float] = field(default_factory=dict)


def sim_over_wall(sim_s: float, run_wall_s: float) -> float:
    """The run's rate: simulated seconds per wall second once every robot registered (progress and summary)."""
    return round(sim_s / run_wall_s, 3) if run_wall_s > 0 else 0.0


def world_metrics(log: str) -> dict[str, Any] | None:
    """The world's last ``world metrics {...}`` line in its log, if it printed one."""
    for line in reversed(log_tail(log, 200)):
        _, found, rest = line.partition("world metrics ")
        if found:
            try:
                return json.loads(rest)
            except ValueError:
                return None
    return None


def _robot_figures(
    lay: generate.Layout, obs: Observer, metrics_line: dict[str, Any] | None
) -> tuple[dict[str, float], dict[str, float], dict[str, int]]:
    """(distance by robot, battery by robot, collisions by kind) from the world's metrics."""
    per_robot_m: dict[str, float] = {}
    battery: dict[str, float] = {}
    collisions = dict.fromkeys(COLLISION_KINDS, 0)
    robots_metrics = (obs.metrics.robots if obs.metrics else None) or (metrics_line or {}).get("robots") or {}
    for r in lay.robots:
        m = robots_metrics.get(r.id, {})
        per_robot_m[r.id] = round(float(m.get("odometer_m", 0.0)), 3)
        if "battery_pct" in m:
            battery[r.id] = round(float(m["battery_pct"]), 3)
        for kind in collisions:
            collisions[kind] += int(m.get(f"collisions_{kind}", 0))
    if not robots_metrics:  # no metrics from the world: count the collision events we heard
        collisions = {k: int(obs.collisions.get(k, 0)) for k in collisions}
    return per_robot_m, battery, collisions


def _task_result(v: TaskView) -> dict[str, Any]:
    return {
        "task_id": v.task_id,
        "station": v.station,
        "state": v.state.value,
        "robot": v.robot,
        "robots": v.robots,
        "rounds": v.round,
        "completed_t": v.completed_t,
    }


def summary(
    *,
    sc: Scenario,
    lay: generate.Layout,
    obs: Observer,
    task_ids: list[str],
    ended: str,
    crashes: list[Crash],
    wall: WallFigures,
    frozen_t: float | None,
    metrics_line: dict[str, Any] | None,
    results_dir: Path,
) -> dict[str, Any]:
    """The summary document; ``frozen_t`` is the stamp at which a lockstep run froze its clock."""
    views = [obs.tasks[t] for t in task_ids if t in obs.tasks]
    completed = [v for v in views if v.state == TaskState.COMPLETED]
    failed = [v for v in views if v.state == TaskState.FAILED]
    per_robot_m, battery, collisions = _robot_figures(lay, obs, metrics_line)
    predictions = [p for v in completed if v.robot and (p := obs.prediction(v.task_id, v.robot)) is not None]
    sim_t = obs.t
    by_topic = obs.message_count(frozen_t)
    robots = {
        r.id: {
            "tasks_completed": sum(1 for v in completed if v.robot == r.id),
            "distance_m": per_robot_m[r.id],
            **({"battery_pct": battery[r.id]} if r.id in battery else {}),
            "start": list(r.start),
        }
        for r in lay.robots
    }
    return {
        "scenario": sc.name,
        "profile": sc.profile,
        "map": sc.map if sc.map in BUILTIN_MAPS else Path(sc.map).name,
        "seed": sc.seed,
        "lockstep": sc.clock == "lockstep",
        "ended": ended,
        "tasks": {
            "total": len(task_ids),
            "completed": len(completed),
            "transferred": sum(1 for v in views if v.transfers),
            "failed": len(failed),
            "lost": len(task_ids) - len(completed) - len(failed),
        },
        "task_results": [_task_result(v) for v in views],
        "help_calls": obs.help_episodes,
        "makespan_s": round(max((v.completed_t or 0.0 for v in completed), default=0.0), 6),
        "sim_time_s": round(sim_t, 6),
        "distance_m": {"total": round(sum(per_robot_m.values()), 3), "per_robot": per_robot_m},
        "predictions": predictions,
        "collisions": collisions,
        "messages": {"total": sum(by_topic.values()), "by_topic": by_topic},
        "robots": robots,
        "stations": [s.id for s in lay.stations],
        "crashes": [{"name": c.name, "reason": c.reason, "log_tail": c.tail} for c in crashes],
        "wall_s": round(wall.wall_s, 3),
        "run_wall_s": round(wall.run_wall_s, 3),
        "sim_over_wall": sim_over_wall(sim_t, wall.run_wall_s),
        "robot_peak_rss_mb": {r.id: wall.rss.get(r.id) for r in lay.robots},
        "wall": {"startup": wall.startup, "cpu_s": {**wall.cpu, "runner": round(sum(os.times()[:2]), 2)}},
        "results_dir": str(results_dir),
    }
