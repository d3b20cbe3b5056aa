"""What ``btfleet run`` checks before it starts anything: the dashboard's port, the map and the layout on it,
the results directory, and what ``--cid-from`` brings.

Each refusal is a ``ScenarioError`` of one line naming the option or the field, raised before a process
is started or a file written. The map is loaded here as the world loads it (``world_server.maps``) and
turned into the grid the world serves (``world_server.grid.to_occupancy_grid``), so the layout the runner
draws later from the world's ``MAP`` answer is this one: a task point in a wall, a station with no room
or a map that does not load is refused here, not after the router and the world started.
"""

from __future__ import annotations

import shutil
import socket
import sqlite3
import tempfile
from pathlib import Path

from fleet.run import generate, results
from fleet.run.scenario import Scenario, ScenarioError


def check(sc: Scenario, out: Path, *, dashboard_port: int | None, map_from: str) -> list[str]:
    """Every check, cheapest first; the notes to show the user (a replaced failed start, a CID without
    training). ``map_from`` names where the map came from in messages (``--map``, ``file: map``)."""
    if dashboard_port is not None:
        port_free(dashboard_port, "--dashboard-port")
    lay = layout(sc, map_from)
    notes = [note] if sc.cid_from and (note := cid_note(Path(sc.cid_from), [r.id for r in lay.robots])) else []
    note = results_dir(out)  # last: it may clear the logs of a failed start
    return notes + ([note] if note else [])


def port_free(port: int, option: str) -> None:
    """``port`` on 127.0.0.1 is free to listen on (0: any port will do)."""
    if not 0 <= port <= 65535:
        raise ScenarioError(f"{option} {port}: not a TCP port (0-65535; 0: any free port)")
    if port == 0:
        return
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds: TIME_WAIT is no owner
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as exc:
            raise ScenarioError(
                f"{option} {port}: 127.0.0.1:{port} is in use ({exc.strerror or exc}); choose another, or 0"
            ) from None


def layout(sc: Scenario, map_from: str) -> generate.Layout:
    """The run's layout on its map, loaded from the map file as the world will load it."""
    from world_server.grid import to_occupancy_grid
    from world_server.maps import MapError, load_map
    from world_server.params import ParamError

    try:
        wmap = load_map(sc.map)
    except (MapError, ParamError, OSError, ValueError) as exc:
        raise ScenarioError(f"{map_from}: {exc}") from None
    return generate.layout(sc, to_occupancy_grid(wmap))


def results_dir(out: Path) -> str | None:
    """Refuse a results directory that holds results; replace one a failed start left (its logs only).

    Returns a note when it replaced one.
    """
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--results {out}: not a directory")
    if not out.exists() or not any(out.iterdir()):
        return None
    marker = out / results.FAILED_START
    if not marker.is_file():
        raise ScenarioError(f"--results {out}: the directory is not empty (results are never mixed)")
    reason = marker.read_text().strip()
    shutil.rmtree(out)
    return f"--results {out}: replaced the logs of the run that failed to start there ({reason})"


def cid_note(from_dir: Path, robots: list[str]) -> str | None:
    """What ``--cid-from`` brings when it is not what a user expects (None when some robot's store there
    holds a retrained network): no store for these robots, or stores whose networks were never retrained,
    so the run starts from their rows and the untrained network, as the earlier run did.

    The stores are read from copies: an earlier run's results are never written to.
    """
    from robot_agent.cid.store import CIDStore
    from robot_agent.config import RobotConfig

    src = results.cid_source(from_dir)
    rows: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="btfleet-cid-check-") as tmp:
        for rid in robots:
            db = src / f"{rid}.db"
            if not db.is_file():
                continue
            for f in (db, src / f"{rid}.db-wal"):
                if f.is_file():
                    shutil.copy2(f, Path(tmp) / f.name)
            try:
                store = CIDStore(Path(tmp) / db.name)
                trained, rows[rid] = store.load_weights() is not None, store.count()
            except (ValueError, OSError, sqlite3.Error) as exc:
                raise ScenarioError(f"--cid-from {from_dir}: {db.name}: {exc}") from None
            store.close()
            if trained:
                return None
    if not rows:
        return f"CID: no robot of this run ({', '.join(robots)}) has a store in {src}; every robot starts empty"
    counts = ", ".join(f"{rid} {n}" for rid, n in rows.items())
    return (
        f"CID: no robot in {from_dir} has a retrained network (CID rows: {counts}; a robot retrains from "
        f"{RobotConfig.retrain_min_rows} rows); starting from {from_dir}'s stores"
    )
