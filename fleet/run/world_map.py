"""The world's map for ``btfleet run``: asked of the world's MAP queryable, and the scenario file over it
(``world.toml``) that adds the stations the map lacks, so the world docks robots there too."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from fleet.run import generate
from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import MapRequest, OccupancyGrid
from protocol.transport import Node


class MapError(RuntimeError):
    """The world did not serve its map."""


def fetch(node: Node, poll: Callable[[], None], timeout: float = 30.0) -> OccupancyGrid:
    """Ask until the world answers with its map; ``poll`` runs between tries (it raises to give up)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        poll()
        for answer in node.query(keys.MAP, WORLD_ID, MapRequest(), timeout=1.0, role="world"):
            if isinstance(answer, OccupancyGrid):
                return answer
        time.sleep(0.1)
    raise MapError(f"the world's map queryable did not answer within {timeout:g} s")


def world_file(path: Path, base: str, scenario_name: str, lay: generate.Layout) -> Path:
    """A scenario over the map ``base`` that adds the layout's stations the map lacks."""
    lines = [f"base = {json.dumps(base)}", f"name = {json.dumps(Path(base).stem + '+' + scenario_name)}"]
    for s in lay.extra_stations():
        docks = ", ".join(f"[{x:g}, {y:g}]" for x, y in s.docks)
        lines.append(
            f'[[stations]]\nid = "{s.id}"\npose = [{s.pose[0]:g}, {s.pose[1]:g}, {s.pose[2]:g}]\n'
            f"dock_points = [{docks}]"
        )
    path.write_text("\n".join(lines) + "\n")
    return path
