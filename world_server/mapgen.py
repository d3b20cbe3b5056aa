"""Built-in maps drawn by code, in ROS ``map_server`` form: a warehouse with aisles and an office with doors.

``generate(name)`` returns a ``Generated``: the grey image exactly as a ``.pgm`` holds it (row 0 at the top,
254 free, 0 occupied, as ``map_saver`` writes them), the YAML keys of its ``.yaml``, and the scenario that
places stations, spawns and people on it (a ``.toml`` with ``base = "<name>.yaml"``). ``write(gen, out)``
writes the three files; ``maps.load_map("warehouse")`` loads the same image in memory through the same
map_server rules, so a built-in name and the written files give the same world. Every shape is a fixed
rectangle: the same name always gives the same bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FREE_SHADE, OCCUPIED_SHADE = 254, 0
RESOLUTION = 0.05
WALL = 0.2
Rect = tuple[float, float, float, float]


@dataclass
class Generated:
    name: str
    #: uint8 shades, row 0 at the top (as the PGM stores it).
    image: np.ndarray
    resolution: float
    origin: tuple[float, float]
    #: Stations, spawns and zones: the scenario's tables (no ``base``).
    scenario: dict[str, Any] = field(default_factory=dict)

    @property
    def yaml_meta(self) -> dict[str, Any]:
        return {
            "image": f"{self.name}.pgm",
            "mode": "trinary",
            "resolution": self.resolution,
            "origin": [self.origin[0], self.origin[1], 0.0],
            "negate": 0,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
        }


class _Canvas:
    """A free rectangle of ``width`` x ``height`` metres with a wall round it; ``block`` draws obstacles."""

    def __init__(self, width: float, height: float) -> None:
        self.cols, self.rows = round(width / RESOLUTION), round(height / RESOLUTION)
        self.cells = np.full((self.rows, self.cols), FREE_SHADE, np.uint8)  # row 0 at the bottom while drawing
        self.width, self.height = width, height
        for rect in ((0, 0, width, WALL), (0, height - WALL, width, height), (0, 0, WALL, height)):
            self.block(rect)
        self.block((width - WALL, 0, width, height))

    def block(self, rect: Rect) -> None:
        x0, y0, x1, y1 = rect
        c0, c1 = round(x0 / RESOLUTION), round(x1 / RESOLUTION)
        r0, r1 = round(y0 / RESOLUTION), round(y1 / RESOLUTION)
        self.cells[max(r0, 0) : min(r1, self.rows), max(c0, 0) : min(c1, self.cols)] = OCCUPIED_SHADE

    def image(self) -> np.ndarray:
        return np.ascontiguousarray(self.cells[::-1])


def warehouse() -> Generated:
    """40 m x 30 m: a staging area on the west side and seven racks in two bays, split by a cross-aisle.

    Racks are 1 m deep with 2.5 m aisles between them, so two robots (0.3 m radius) can pass; the aisles
    open onto a bottom, a top, an east and a 3 m cross aisle, so every aisle has two ends.
    """
    canvas = _Canvas(40.0, 30.0)
    for i in range(7):
        y0 = 3.0 + i * 3.5
        canvas.block((10.0, y0, 21.5, y0 + 1.0))
        canvas.block((24.5, y0, 35.0, y0 + 1.0))
    # Pillars of the staging area's roof: obstacles to plan round on the way in.
    for y in (10.0, 20.0):
        canvas.block((6.0, y - 0.3, 6.6, y + 0.3))
    scenario = {
        "name": "warehouse",
        "stations": [
            {"id": "s1", "pose": [2.5, 6.0, 0.0], "docks": 3},
            {"id": "s2", "pose": [2.5, 24.0, 0.0], "docks": 3},
            {"id": "s3", "pose": [38.0, 15.0, math.pi], "docks": 3},
        ],
        "zones": [
            {"rect": [1.0, 11.0, 8.0, 19.0], "count": 2, "speed": 0.5, "radius": 0.3},
            {"rect": [22.0, 1.0, 24.0, 29.0], "count": 1, "speed": 0.4, "radius": 0.3},
        ],
    }
    return Generated("warehouse", canvas.image(), RESOLUTION, (0.0, 0.0), scenario)


def office() -> Generated:
    """30 m x 20 m: a lobby on the west side, a 3 m corridor, and ten rooms that open on it by 1.2 m doors.

    Each room (5 m wide, 8.3 m deep) has a desk; the doors alternate between the rooms' two ends, so a
    path into a room turns. The corridor's east end holds the mail room's station.
    """
    width, height = 30.0, 20.0
    canvas = _Canvas(width, height)
    south_wall, north_wall = 8.3, 11.5  # the corridor runs between them, 3 m wide
    lobby_x, room_w, door = width - WALL - 5 * 5.0, 5.0, 1.2
    for i in range(6):  # the walls between rooms, and the lobby's
        x = lobby_x + i * room_w
        canvas.block((x - WALL / 2, 0.0, x + WALL / 2, south_wall))
        canvas.block((x - WALL / 2, north_wall + WALL, x + WALL / 2, height))
    for i in range(5):
        x0 = lobby_x + i * room_w
        for wall_y, desk_y, first in ((south_wall, 3.0, i % 2 == 0), (north_wall, height - 4.0, i % 2 == 1)):
            left = 1.0 if first else room_w - 1.0 - door
            canvas.block((x0, wall_y, x0 + left, wall_y + WALL))
            canvas.block((x0 + left + door, wall_y, x0 + room_w, wall_y + WALL))
            canvas.block((x0 + 1.5, desk_y, x0 + 3.5, desk_y + 1.0))
    scenario = {
        "name": "office",
        "stations": [
            {"id": "s1", "pose": [1.0, 10.0, 0.0], "docks": 3},
            {"id": "s2", "pose": [28.5, 10.0, math.pi], "docks": 1},
        ],
        "spawns": [[2.5, 4.0, 0.0], [2.5, 16.0, 0.0], [2.5, 6.0, 0.0], [2.5, 14.0, 0.0]],
        "zones": [{"rect": [6.0, 9.0, 26.0, 11.0], "count": 2, "speed": 0.4, "radius": 0.3}],
    }
    return Generated("office", canvas.image(), RESOLUTION, (0.0, 0.0), scenario)


GENERATORS = {"warehouse": warehouse, "office": office}


def generate(name: str) -> Generated:
    try:
        return GENERATORS[name]()
    except KeyError:
        raise KeyError(f"no generated map {name!r} (known: {', '.join(GENERATORS)})") from None


# Files ------------------------------------------------------------------------------------------------------------


def write(gen: Generated, out: Path) -> list[Path]:
    """``<name>.pgm``, ``<name>.yaml`` (map_server) and ``<name>.toml`` (the scenario over it) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    pgm, yaml, toml = (out / f"{gen.name}.{ext}" for ext in ("pgm", "yaml", "toml"))
    rows, cols = gen.image.shape
    pgm.write_bytes(f"P5\n# btfleet map {gen.name}\n{cols} {rows}\n255\n".encode() + gen.image.tobytes())
    yaml.write_text("".join(f"{k}: {_yaml(v)}\n" for k, v in gen.yaml_meta.items()))
    toml.write_text(scenario_toml(gen))
    return [yaml, pgm, toml]


def scenario_toml(gen: Generated) -> str:
    lines = [
        f"# Stations, spawns and people on the generated map {gen.name}.yaml (btfleet map generate {gen.name}).",
        f"name = {_toml(gen.scenario.get('name', gen.name))}",
        f"base = {_toml(gen.name + '.yaml')}",
    ]
    for key in ("stations", "spawns", "zones"):
        if key in gen.scenario:
            items = ",\n".join(f"  {_toml(v)}" for v in gen.scenario[key])
            lines.append(f"{key} = [\n{items},\n]")
    return "\n".join(lines) + "\n"


def _yaml(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def _toml(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")
