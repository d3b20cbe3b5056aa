"""Fixtures for world tests: a real ``btfleet world`` process on this test's router, and test robots."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import REPO, btfleet_cmd, read_line_with
from tests.factories import closing
from tests.world_server.client import WorldClient

ARENA = Path(__file__).parent / "maps" / "arena.toml"


def shared_maps() -> Path:
    """The real ROS maps: ``../shared/maps`` beside the repository, else /work/shared/maps."""
    beside = REPO.parent / "shared" / "maps"
    return beside if beside.is_dir() else Path("/work/shared/maps")


@pytest.fixture
def start_world(spawn, router_endpoint, fleet):
    """Start ``btfleet world`` (lockstep on the arena unless told otherwise); returns the process."""

    def start(*args: str, map_: str | Path = ARENA, lockstep: bool = True):
        cmd = btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map", str(map_), *args)
        if lockstep:
            cmd.append("--lockstep")
        proc = spawn(cmd)
        read_line_with(proc, "world ready", timeout=20)
        return proc

    return start


@pytest.fixture
def robots(router_endpoint, fleet):
    """Factory of test robots (``WorldClient``) on this test's router; all closed at the end."""
    yield from closing(lambda robot_id="r1", alive=True: WorldClient(router_endpoint, fleet, robot_id, alive))


def step_all(clients: list[WorldClient], commands: list[tuple[float, float] | None]):
    """One lockstep step for several robots: every one reads step k, then each commands and reports done."""
    states = [c.await_step() for c in clients]
    for client, cmd in zip(clients, commands, strict=True):
        if cmd is not None:
            client.command(*cmd)
        client.finish_step()
    return states
