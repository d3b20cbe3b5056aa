"""Static maps: ROS ``map_server`` YAML + PGM/PNG, btfleet's native TOML map, and the built-in ``paper`` map.

All three load into one ``WorldMap``: an occupancy grid (served to robots on the MAP queryable), the
static collision geometry as few merged rectangles and polygons, stations with dock points, spawn poses,
dynamic-obstacle zones and parameter tables. ``load_map("paper" | "x.yaml" | "x.toml")`` picks the loader.

ROS semantics follow map_server / nav2 map_io: ``p = (255 - shade) / 255`` (``shade / 255`` when
``negate``); trinary: ``p > occupied_thresh`` occupied, ``p < free_thresh`` free, else unknown; scale:
between the thresholds the value is scaled to 0..100; raw: the pixel value itself. Unknown cells are
obstacles for the physics unless the YAML says ``unknown_is_free: true`` (a btfleet extension).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import grid as gridlib
from .images import MapError, read_image
from .params import ObstacleParams, ParamError, Params, build, from_tables

DATA = Path(__file__).resolve().parent / "data"
#: The built-in map names: ``paper`` is a native TOML file; the others are drawn by ``mapgen`` as ROS maps.
BUILTIN = {
    "paper": "the seed's 50 m x 50 m area: two long walls, blocks, two stations",
    "warehouse": "40 m x 30 m: seven racks in two bays with 2.5 m aisles, three stations (ROS map)",
    "office": "30 m x 20 m: a corridor and ten rooms with 1.2 m doors, two stations (ROS map)",
}
Rect = tuple[float, float, float, float]
Pose3 = tuple[float, float, float]

__all__ = [
    "BUILTIN",
    "MapError",
    "StationSpec",
    "WorldMap",
    "ZoneSpec",
    "load_generated",
    "load_map",
    "load_ros_map",
    "load_toml_map",
]


@dataclass
class StationSpec:
    id: str
    pose: Pose3
    docks: list[tuple[float, float]]


@dataclass
class ZoneSpec:
    """Where ``count`` dynamic obstacles wander: random free goals inside ``rect``."""

    rect: Rect
    obstacle: ObstacleParams


@dataclass
class WorldMap:
    name: str
    resolution: float
    origin: tuple[float, float]
    #: int8 cells, row 0 at the bottom: 0 free, 100 occupied, -1 unknown (see ``grid``).
    grid: np.ndarray
    #: Static collision geometry: merged rectangles and (possibly concave) polygons, in metres.
    rects: list[Rect] = field(default_factory=list)
    polygons: list[list[tuple[float, float]]] = field(default_factory=list)
    stations: list[StationSpec] = field(default_factory=list)
    spawns: list[Pose3] = field(default_factory=list)
    zones: list[ZoneSpec] = field(default_factory=list)
    params: Params = field(default_factory=Params)

    @property
    def bounds(self) -> Rect:
        ox, oy = self.origin
        rows, cols = self.grid.shape
        return (ox, oy, ox + cols * self.resolution, oy + rows * self.resolution)

    @property
    def size(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.bounds
        return (x1 - x0, y1 - y0)


def load_map(spec: str | Path) -> WorldMap:
    """A built-in map by name, or a ``.yaml``/``.yml`` ROS map, or a ``.toml`` native map or scenario."""
    text = str(spec)
    if text == "paper":
        return load_toml_map(DATA / "paper.toml")
    if text in BUILTIN:
        return load_generated(text)
    path = Path(text)
    if path.suffix.lower() in (".yaml", ".yml"):
        return load_ros_map(path)
    if path.suffix.lower() == ".toml":
        return load_toml_map(path)
    raise MapError(f"unknown map {text!r}: use a built-in name ({', '.join(BUILTIN)}), a .yaml ROS map or a .toml map")


# ROS map_server --------------------------------------------------------------------------------------------------


def parse_simple_yaml(text: str, where: str) -> dict[str, Any]:
    """The flat ``key: value`` YAML of map_server files (scalars and ``[a, b, c]`` lists)."""
    out: dict[str, Any] = {}
    for n, raw in enumerate(text.splitlines(), 1):
        line = _strip_comment(raw).strip()
        if not line or line == "---":
            continue
        key, sep, value = line.partition(":")
        if not sep or not key.strip():
            raise MapError(f"{where}:{n}: expected 'key: value', got {raw.strip()!r}")
        out[key.strip()] = _yaml_value(value.strip(), f"{where}:{n}")
    return out


def _strip_comment(line: str) -> str:
    quote = None
    for i, ch in enumerate(line):
        if ch in "'\"":
            quote = None if quote == ch else (quote or ch)
        elif ch == "#" and quote is None and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def _yaml_value(value: str, where: str) -> Any:
    if value.startswith("[") and value.endswith("]"):
        return [_yaml_value(v.strip(), where) for v in value[1:-1].split(",") if v.strip()]
    if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
        return value[1:-1]
    low = value.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    try:
        return int(value)
    except ValueError:
        pass
    try:
        return float(value)
    except ValueError:
        return value


_MODES = ("trinary", "scale", "raw")


def load_ros_map(path: str | Path) -> WorldMap:
    """A ROS map_server map: the YAML and the PGM/PNG image it names (relative to the YAML)."""
    path = Path(path)
    try:
        meta = parse_simple_yaml(path.read_text(), str(path))
    except OSError as exc:
        raise MapError(f"{path}: cannot read map YAML: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise MapError(f"{path}: not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    return ros_map(meta, path)


def load_generated(name: str) -> WorldMap:
    """A ``mapgen`` map: its image through the map_server rules, then its stations, spawns and zones."""
    from . import mapgen

    gen = mapgen.generate(name)
    where = Path(f"<built-in {name}>")
    base = ros_map(gen.yaml_meta, where, pixels=gen.image[:, :, None])
    return _overlay(base, gen.scenario, where, has_base=True)


def ros_map(meta: dict[str, Any], path: Path, pixels: np.ndarray | None = None) -> WorldMap:
    """A map_server map from its YAML keys and its image (rows, cols, channels; row 0 at the top).

    Without ``pixels`` the image the YAML names is read (relative to ``path``), once the keys are valid.
    """
    missing = [k for k in ("image", "resolution", "origin") if k not in meta]
    if missing:
        raise MapError(f"{path}: missing key(s) {', '.join(missing)}")
    resolution = _number(meta["resolution"], f"{path}: resolution", positive=True)
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) < 2:
        raise MapError(f"{path}: origin must be [x, y, yaw], got {origin!r}")
    ox, oy = (_number(v, f"{path}: origin") for v in origin[:2])
    mode = str(meta.get("mode", "trinary")).lower()
    if mode not in _MODES:
        raise MapError(f"{path}: mode {mode!r} is not one of {', '.join(_MODES)}")
    occ_t = _number(meta.get("occupied_thresh", 0.65), f"{path}: occupied_thresh")
    free_t = _number(meta.get("free_thresh", 0.196), f"{path}: free_thresh")
    if not 0 <= free_t < occ_t <= 1:
        raise MapError(f"{path}: need 0 <= free_thresh < occupied_thresh <= 1, got {free_t} and {occ_t}")
    negate = bool(meta.get("negate", 0))
    if pixels is None:
        pixels = read_image(path.parent / str(meta["image"]))
    cells = classify(pixels, mode, negate, occ_t, free_t)
    unknown_free = bool(meta.get("unknown_is_free", False))
    obstacle_min = int(meta.get("obstacle_min", 65))
    blocked = (cells >= obstacle_min) | ((cells == gridlib.UNKNOWN) & (not unknown_free))
    return WorldMap(
        name=path.stem,
        resolution=resolution,
        origin=(ox, oy),
        grid=cells,
        rects=gridlib.cells_to_rects(blocked, resolution, (ox, oy)),
    )


def classify(pixels: np.ndarray, mode: str, negate: bool, occ_t: float, free_t: float) -> np.ndarray:
    """Grid cells (row 0 at the bottom) of an image (row 0 at the top), as nav2's map_io does it."""
    channels = pixels.shape[2]
    colour = pixels[:, :, : 3 if channels >= 3 else 1].astype(np.float64)
    has_alpha = channels in (2, 4)
    alpha = pixels[:, :, -1].astype(np.float64) if has_alpha else np.full(pixels.shape[:2], 255.0)
    parts = [colour[:, :, i] for i in range(colour.shape[2])]
    if mode == "trinary" and has_alpha:
        parts.append(255.0 - alpha)  # map_io averages the alpha in, in trinary mode
    shade = sum(parts) / len(parts) / 255.0
    occ = shade if negate else 1.0 - shade
    cells = np.full(shade.shape, gridlib.UNKNOWN, np.int8)
    if mode == "raw":
        value = np.rint(shade * 255.0)
        ok = value <= 100
        cells[ok] = value[ok].astype(np.int8)
    else:
        cells[occ > occ_t] = gridlib.OCCUPIED
        cells[occ < free_t] = gridlib.FREE
        if mode == "scale":
            between = (occ >= free_t) & (occ <= occ_t)
            cells[occ >= occ_t] = gridlib.OCCUPIED
            cells[between] = np.rint((occ[between] - free_t) / (occ_t - free_t) * 100.0).astype(np.int8)
            cells[alpha < 255] = gridlib.UNKNOWN
    return np.ascontiguousarray(cells[::-1])


# Native TOML ------------------------------------------------------------------------------------------------------

_TOP_KEYS = {"name", "base", "bounds", "resolution", "obstacles", "stations", "spawns", "zones", "world", "battery"}
_TOP_KEYS |= {"sensors", "obstacle_defaults"}


def load_toml_map(path: str | Path) -> WorldMap:
    """A native map, or a scenario over a ``base`` map (built-in name or ROS YAML, relative to the file)."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as exc:
        raise MapError(f"{path}: cannot read map: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise MapError(f"{path}: not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise MapError(f"{path}: not valid TOML: {exc}") from None
    try:
        return _from_doc(doc, path)
    except ParamError as exc:
        raise MapError(f"{path}: {exc}") from None


def _from_doc(doc: dict[str, Any], path: Path) -> WorldMap:
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise MapError(f"{path}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(_TOP_KEYS))})")
    if "base" in doc:
        base_spec = str(doc["base"])
        base = load_map(base_spec if base_spec in BUILTIN else path.parent / base_spec)
        if "bounds" in doc or "resolution" in doc:
            raise MapError(f"{path}: a map with a base takes its bounds and resolution from the base")
    else:
        base = _empty_map(doc, path)
    return _overlay(base, doc, path, has_base="base" in doc)


def _overlay(wmap: WorldMap, doc: dict[str, Any], path: Path, has_base: bool) -> WorldMap:
    """``wmap`` with the document's obstacles, parameter tables, stations, spawns and zones added."""
    wmap.name = str(doc.get("name", path.stem))
    rects, polygons = _obstacles(doc.get("obstacles", []), path)
    wmap.rects = wmap.rects + rects
    wmap.polygons = wmap.polygons + polygons
    drawn = gridlib.rasterize(wmap.grid.shape, wmap.resolution, wmap.origin, rects, polygons)
    wmap.grid = np.maximum(wmap.grid, drawn)
    tables = {k: doc[k] for k in ("world", "battery", "sensors") if k in doc}
    if tables or not has_base:
        wmap.params = from_tables(tables)
    wmap.stations = wmap.stations + _stations(doc.get("stations", []), wmap.params.world, path)
    wmap.spawns = wmap.spawns + [_pose(s, f"{path}: spawns[{i}]") for i, s in enumerate(doc.get("spawns", []))]
    defaults = doc.get("obstacle_defaults", {})
    wmap.zones = wmap.zones + [_zone(z, defaults, f"{path}: zones[{i}]") for i, z in enumerate(doc.get("zones", []))]
    ids = [s.id for s in wmap.stations]
    if len(set(ids)) != len(ids):
        raise MapError(f"{path}: station ids must be unique, got {ids}")
    _check_inside(wmap, path)
    return wmap


def _empty_map(doc: dict[str, Any], path: Path) -> WorldMap:
    if "bounds" not in doc:
        raise MapError(f"{path}: a map without a base needs bounds = [xmin, ymin, xmax, ymax]")
    x0, y0, x1, y1 = _rect(doc["bounds"], f"{path}: bounds")
    res = _number(doc.get("resolution", 0.1), f"{path}: resolution", positive=True)
    cols, rows = math.ceil((x1 - x0) / res - 1e-9), math.ceil((y1 - y0) / res - 1e-9)
    if cols * rows > 25_000_000:
        raise MapError(f"{path}: grid of {cols}x{rows} cells is too large; use a coarser resolution")
    return WorldMap(name=path.stem, resolution=res, origin=(x0, y0), grid=np.zeros((rows, cols), np.int8))


def _obstacles(items: Any, path: Path) -> tuple[list[Rect], list[list[tuple[float, float]]]]:
    rects, polygons = [], []
    for i, item in enumerate(_list(items, f"{path}: obstacles")):
        where = f"{path}: obstacles[{i}]"
        if not isinstance(item, dict) or len(set(item) & {"rect", "polygon"}) != 1 or set(item) - {"rect", "polygon"}:
            raise MapError(f"{where}: give exactly one of rect = [x0, y0, x1, y1] or polygon = [[x, y], ...]")
        if "rect" in item:
            rects.append(_rect(item["rect"], where))
        else:
            pts = [tuple(_numbers(p, 2, f"{where}: polygon point")) for p in _list(item["polygon"], where)]
            if len(pts) < 3 or abs(_area(pts)) < 1e-9:
                raise MapError(f"{where}: a polygon needs at least 3 points enclosing an area")
            polygons.append(pts)
    return rects, polygons


def _stations(items: Any, world, path: Path) -> list[StationSpec]:
    out = []
    for i, item in enumerate(_list(items, f"{path}: stations")):
        where = f"{path}: stations[{i}]"
        if not isinstance(item, dict) or "id" not in item or "pose" not in item:
            raise MapError(f"{where}: needs id and pose = [x, y, theta], plus docks = N or dock_points")
        extra = set(item) - {"id", "pose", "docks", "dock_points"}
        if extra:
            raise MapError(f"{where}: unknown key(s) {', '.join(sorted(extra))}")
        from protocol.keys import KeyGrammarError, check_name

        try:
            check_name("station id", str(item["id"]))
        except KeyGrammarError as exc:
            raise MapError(f"{where}: {exc}") from None
        pose = _pose(item["pose"], where)
        if "dock_points" in item:
            docks = [tuple(_numbers(p, 2, f"{where}: dock_points")) for p in _list(item["dock_points"], where)]
        else:
            count = item.get("docks", 1)
            if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= 100:
                raise MapError(f"{where}: docks must be a whole number 0..100, got {count!r}")
            docks = dock_layout(pose, count, world.dock_offset, world.dock_spacing)
        out.append(StationSpec(id=str(item["id"]), pose=pose, docks=docks))
    return out


def dock_layout(pose: Pose3, count: int, offset: float, spacing: float) -> list[tuple[float, float]]:
    """``count`` dock points in a row ``offset`` metres in front of a station, ``spacing`` apart."""
    x, y, th = pose
    fx, fy, nx, ny = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
    lateral = [(i - (count - 1) / 2) * spacing for i in range(count)]
    return [(x + offset * fx + d * nx, y + offset * fy + d * ny) for d in lateral]


def _zone(item: Any, defaults: Any, where: str) -> ZoneSpec:
    if not isinstance(item, dict) or "rect" not in item:
        raise MapError(f"{where}: needs rect = [x0, y0, x1, y1] (and count, speed, radius, mass, pause_s)")
    rect = _rect(item["rect"], where)
    table = {**(defaults if isinstance(defaults, dict) else {}), **{k: v for k, v in item.items() if k != "rect"}}
    return ZoneSpec(rect=rect, obstacle=build(ObstacleParams, table, where.split(": ")[-1]))


def _check_inside(wmap: WorldMap, path: Path) -> None:
    x0, y0, x1, y1 = wmap.bounds
    points = [(s.id, p) for s in wmap.stations for p in [s.pose[:2], *s.docks]]
    points += [(f"spawn {i}", p[:2]) for i, p in enumerate(wmap.spawns)]
    for name, (x, y) in points:
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise MapError(f"{path}: {name} point ({x:g}, {y:g}) lies outside the map bounds {wmap.bounds}")


# Small validators ------------------------------------------------------------------------------------------------


def _number(value: Any, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapError(f"{where}: expected a number, got {value!r}")
    if positive and value <= 0:
        raise MapError(f"{where}: must be > 0, got {value!r}")
    return float(value)


def _numbers(value: Any, n: int, where: str) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise MapError(f"{where}: expected {n} numbers, got {value!r}")
    return [_number(v, where) for v in value]


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise MapError(f"{where}: expected a list, got {value!r}")
    return value


def _rect(value: Any, where: str) -> Rect:
    x0, y0, x1, y1 = _numbers(value, 4, where)
    if not (x1 > x0 and y1 > y0):
        raise MapError(f"{where}: rect [x0, y0, x1, y1] needs x1 > x0 and y1 > y0, got {value!r}")
    return (x0, y0, x1, y1)


def _pose(value: Any, where: str) -> Pose3:
    if isinstance(value, list) and len(value) == 2:
        value = [*value, 0.0]
    x, y, th = _numbers(value, 3, where)
    return (x, y, th)


def _area(pts: list[tuple[float, float]]) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True))
