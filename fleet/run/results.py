"""A run's results directory: ``layout.json``, ``events.jsonl``, ``summary.json``, the robots' CID databases,
and the table.

``events.jsonl`` holds one JSON object per line, ``{"t": simulated seconds, "kind": ..., fields}``,
sorted by time and then by content, so two lockstep runs with the same random seed give the same file.
Fields measured on the wall clock (``wall_s``, ``run_wall_s``, ``sim_over_wall``, peak RSS, start-up times)
are kept in the summary's ``wall`` entries and in ``WALL_KEYS``; everything else is simulated.

A run that failed to start leaves its logs and ``failed-start.txt`` (the reason); a rerun into the same
directory replaces such a directory instead of refusing it (``fleet.run.preflight``).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import msgspec

from fleet.run import generate
from protocol.codec import to_json

#: Summary keys whose values depend on the wall clock or the machine (left out of determinism checks).
WALL_KEYS = ("wall_s", "run_wall_s", "sim_over_wall", "robot_peak_rss_mb", "wall", "results_dir", "processes")
#: The marker of a results directory whose run failed to start: it holds the reason.
FAILED_START = "failed-start.txt"
_KIND_ORDER = {"submitted": 0, "task_state": 1, "award": 2, "award_ack": 3, "transfer_auction": 4, "transfer": 5}


def _sort_key(event: dict[str, Any]) -> tuple:
    return (event["t"], _KIND_ORDER.get(event["kind"], 9), event["kind"], json.dumps(event, sort_keys=True))


def sorted_events(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Events in a fixed order: simulated time, then kind, then content; wall-only events last."""
    sim = [e for e in events if not e.get("wall")]
    wall = [e for e in events if e.get("wall")]
    return sorted(sim, key=_sort_key) + wall


def write_layout(path: Path, fleet: str, router: str, map_: str, lay: generate.Layout) -> None:
    """What the run placed where: stations, robots and tasks, as the generator drew them."""
    doc = {
        "fleet": fleet,
        "router": router,
        "map": map_,
        "stations": [
            {"id": s.id, "pose": list(s.pose), "docks": [list(d) for d in s.docks], "in_map": s.in_map}
            for s in lay.stations
        ],
        "robots": [
            {
                "id": r.id,
                "capabilities": r.capabilities,
                "max_v": r.max_v,
                "start": list(r.start),
                "battery": msgspec.to_builtins(r.battery),
            }
            for r in lay.robots
        ],
        "tasks": [
            {
                "index": t.index,
                "start": list(t.start),
                "goal": list(t.goal),
                "station": t.station,
                "requirements": t.requirements,
                "priority": t.priority,
                "release_s": t.release_s,
                "subtasks": msgspec.to_builtins(t.subtasks),
            }
            for t in lay.tasks
        ],
    }
    path.write_text(json.dumps(doc, indent=2) + "\n")


def write_events(path: Path, events: list[dict[str, Any]]) -> None:
    with open(path, "w") as f:
        for event in sorted_events(events):
            f.write(to_json(event) + "\n")


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(_jsonable(summary), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return "Infinity" if value > 0 else ("-Infinity" if value < 0 else "NaN")
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def write_failed_start(results_dir: Path, reason: str) -> None:
    """Mark ``results_dir`` as the logs of a run that failed to start (a rerun may replace it)."""
    (results_dir / FAILED_START).write_text(reason + "\n")


def cid_source(from_dir: Path) -> Path:
    """Where an earlier run's CID databases are: its ``cid/`` folder, or ``from_dir`` itself."""
    return from_dir / "cid" if (from_dir / "cid").is_dir() else from_dir


def seed_cid(from_dir: Path, to_dir: Path, robots: list[str]) -> list[str]:
    """Copy each robot's CID files (``<id>.*`` under ``from_dir/cid``) into ``to_dir``; return what was copied.

    The database holds the rows and the trained weights; its ``-wal`` file comes along, so what a robot
    killed mid-run had written still counts.
    """
    src = cid_source(from_dir)
    to_dir.mkdir(parents=True, exist_ok=True)
    copied = []
    for robot in robots:
        for f in sorted(src.glob(f"{robot}.*")):
            if f.is_file() and not f.name.endswith("-shm"):
                shutil.copy2(f, to_dir / f.name)
                copied.append(f.name)
    return copied


def table(summary: dict[str, Any]) -> str:
    """The summary as a few aligned lines for the terminal."""
    t = summary["tasks"]
    rows = [
        ("tasks", f"{t['completed']}/{t['total']} completed, {t['failed']} failed, {t['lost']} lost, "
                  f"{t['transferred']} transferred"),
        ("help calls", str(summary["help_calls"])),
        ("makespan", f"{summary['makespan_s']:.1f} s simulated"),
        ("distance", f"{summary['distance_m']['total']:.1f} m in all"),
        ("collisions", ", ".join(f"{k} {v}" for k, v in summary["collisions"].items())),
        ("messages", f"{summary['messages']['total']} coordination messages"),
        ("time", time_text(summary)),
    ]  # fmt: skip
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    robots = summary.get("robots", {})
    if robots:
        lines.append("")
        lines.append(f"{'robot':<8}{'tasks':>6}{'distance m':>12}{'battery %':>11}{'peak RSS MB':>13}")
        for rid, r in robots.items():
            battery, rss = _figure(r.get("battery_pct")), _figure(summary["robot_peak_rss_mb"].get(rid))
            lines.append(f"{rid:<8}{r['tasks_completed']:>6}{r['distance_m']:>12.1f}{battery:>11}{rss:>13}")
    for crash in summary.get("crashes", []):
        lines.append(f"CRASH {crash['name']}: {crash['reason']}")
    return "\n".join(lines)


def time_text(summary: dict[str, Any]) -> str:
    """Simulated seconds in the wall seconds they took once every robot had registered, and their quotient
    (the rate the progress line shows too); then the whole wall time, set-up and stop included."""
    clock = "lockstep" if summary["lockstep"] else "free clock"
    return (
        f"{summary['sim_time_s']:.1f} s simulated in {summary.get('run_wall_s', 0.0):.1f} s wall after every robot "
        f"registered ({summary['sim_over_wall']:.1f}x, {clock}); {summary['wall_s']:.1f} s wall in all"
    )


def _figure(value: float | None) -> str:
    """A figure of the robots table; "-" where the run has none (an interrupted run has no world metrics)."""
    return "-" if value is None or not math.isfinite(value) else f"{value:.1f}"
