"""Flatten run summaries into rows: per task predictions, per run totals; CSV writing."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any


def task_index(results: Path) -> dict[str, int]:
    """Task id -> submission index (the ``index`` of ``layout.json``), from the run's ``submitted`` events."""
    out = {}
    with (results / "events.jsonl").open() as f:
        for line in f:
            ev = json.loads(line)
            if ev.get("kind") == "submitted":
                out[ev["task_id"]] = int(ev["index"])
    return out


def prediction_rows(config: str, nr: int, nt: int, summary: dict[str, Any]) -> list[dict]:
    rows = []
    for p in summary.get("predictions", []):
        dt = p["dT_pred_min"] - p["dT_actual_min"]
        db = p["dB_pred_pct"] - p["dB_actual_pct"]
        rows.append(
            {
                "config": config,
                "robots": nr,
                "tasks_per_robot": nt,
                "task_id": p["task_id"],
                "robot": p["robot"],
                "dT_pred_min": p["dT_pred_min"],
                "dT_actual_min": p["dT_actual_min"],
                "dT_error_min": dt,
                "dB_pred_pct": p["dB_pred_pct"],
                "dB_actual_pct": p["dB_actual_pct"],
                "dB_error_pct": db,
                "distance_m": p["distance_m"],
            }
        )
    return rows


def run_row(config: str, nr: int, nt: int, rc: int, summary: dict[str, Any]) -> dict:
    t = summary["tasks"]
    return {
        "config": config,
        "robots": nr,
        "tasks_per_robot": nt,
        "exit": rc,
        "tasks": t["total"],
        "completed": t["completed"],
        "failed": t["failed"],
        "lost": t["lost"],
        "transferred": t["transferred"],
        "makespan_s": summary.get("makespan_s"),
        "distance_m": summary["distance_m"]["total"],
        "help_calls": summary.get("help_calls"),
        "collisions": sum(summary.get("collisions", {}).values()),
        "messages": summary.get("messages", {}).get("total"),
        "wall_s": summary.get("wall_s"),
    }


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not rows:
        path.write_text("")
        return
    keys = list(rows[0])
    for r in rows[1:]:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k)) for k in keys})


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if math.isinf(v) else round(v, 6))
    return v
