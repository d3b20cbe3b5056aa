"""The dashboard's sections as data, built from a ``FleetState``: one builder per section, looked up in
``BUILDERS`` (``FleetState.section_json`` caches the JSON text per version)."""

from __future__ import annotations

import base64
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from protocol.codec import to_jsonable

if TYPE_CHECKING:
    from fleet.dashboard.state import FleetState


def _clock(state: FleetState) -> Any:
    return state.clock


def _map(state: FleetState) -> Any:
    if state.grid is None:
        return None
    info = state.grid.info
    return {
        "name": info.name,
        "resolution": info.resolution,
        "width": info.width,
        "height": info.height,
        "origin": {"x": info.origin.x, "y": info.origin.y},
        "data": base64.b64encode(state.grid.data).decode("ascii"),
        "stations": [to_jsonable(s) for s in state.grid.stations],
        "spawns": [to_jsonable(s) for s in state.grid.spawns],
    }


def _world(state: FleetState) -> Any:
    return {
        "t": state.clock["t"] if state.clock else None,
        "robots": state.poses,
        "obstacles": state.obstacles,
        "stations": state.stations_static,
    }


def _robots(state: FleetState) -> Any:
    return {rid: row.as_json() for rid, row in sorted(state.robots.items())}


def _tasks(state: FleetState) -> Any:
    return {tid: row.as_json() for tid, row in sorted(state.tasks.items())}


def _help(state: FleetState) -> Any:
    calls = sorted(state.help.values(), key=lambda h: (h["resolved"], -h["t"]))
    return {"calls": calls, "alerts": list(state.alerts)}


def _bt(state: FleetState) -> Any:
    return state.bt


def _trees(state: FleetState) -> Any:
    return {rid: {"nodes": len(tree.nodes), "has_xml": bool(tree.xml)} for rid, tree in sorted(state.trees.items())}


def _paths(state: FleetState) -> Any:
    return state.paths


def _blackboard(state: FleetState) -> Any:
    return state.blackboards


def _stations(state: FleetState) -> Any:
    ids = sorted(set(state.station_info) | set(state.station_alive) | {s["id"] for s in state.stations_static})
    out = {}
    for sid in ids:
        info = state.station_info.get(sid, {"id": sid})
        out[sid] = {**info, "alive": state.station_alive.get(sid)}
    return out


def _meta(state: FleetState) -> Any:
    return {
        "fleet": state.fleet,
        "received": state.received,
        "dropped": dict(state.dropped),
        "errors": dict(state.errors),
        "prediction_errors": state.prediction_errors,
        "history_frames": len(state.history),
    }


#: Every section, in the order of ``/api/state``.
BUILDERS: dict[str, Callable[[FleetState], Any]] = {
    "clock": _clock,
    "map": _map,
    "world": _world,
    "robots": _robots,
    "tasks": _tasks,
    "help": _help,
    "bt": _bt,
    "trees": _trees,
    "stations": _stations,
    "meta": _meta,
    "paths": _paths,
    "blackboard": _blackboard,
}
