"""Fixtures for robot tests: a real lockstep world, real ``btfleet robot`` processes, a scripted station."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import btfleet_cmd, read_line_with
from tests.factories import closing
from tests.robot_agent.helpers import ScriptedStation
from tests.world_server.client import WorldClient
from tests.world_server.conftest import shared_maps

HALL = Path(__file__).parent / "maps" / "hall.toml"
WAREHOUSE = shared_maps() / "warehouse.yaml"


@pytest.fixture
def start_world(spawn, router_endpoint, fleet):
    """``btfleet world`` in lockstep (dt 0.1 s unless told otherwise) on the hall map, or ``map_``."""

    def start(*args: str, map_: str | Path = HALL, dt: float = 0.1):
        cmd = btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map", str(map_), "--lockstep",
                          "--dt", str(dt), *args)  # fmt: skip
        proc = spawn(cmd)
        read_line_with(proc, "world ready", timeout=30)
        return proc

    return start


@pytest.fixture
def start_robot(spawn, router_endpoint, fleet, tmp_path):
    """``btfleet robot`` with its CID in this test's tmp dir; waits for ``robot R ready``."""

    def start(robot_id: str = "r1", *args: str, db: Path | None = None):
        db = db or tmp_path / f"{robot_id}.cid.db"
        cmd = btfleet_cmd("robot", "--fleet", fleet, "--connect", router_endpoint, "--id", robot_id, "--cid-db",
                          str(db), *args)  # fmt: skip
        proc = spawn(cmd)
        read_line_with(proc, f"robot {robot_id} ready", timeout=40)
        return proc

    return start


@pytest.fixture
def station(router_endpoint, fleet):
    """Scripted stations (``ScriptedStation``, ``s1`` unless told otherwise) on this test's router."""
    yield from closing(lambda sid="s1": ScriptedStation(router_endpoint, fleet, sid))


@pytest.fixture
def observer(router_endpoint, fleet):
    """A world listener (no body, no liveliness): robot states, snapshots, events."""
    client = WorldClient(router_endpoint, fleet, "observer", alive=False)
    yield client
    client.close()
