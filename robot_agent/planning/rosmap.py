"""Loader for ROS map_server maps (a YAML file next to a PGM image), for benches and tests.

Only the keys map_server writes are read (image, resolution, origin, negate, occupied_thresh,
free_thresh, mode); the YAML is flat, so it is parsed here without a YAML library.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from .grid import GridMap


def load_ros_map(yaml_path: str | Path) -> GridMap:
    """Read a ROS map: pixels darker than ``occupied_thresh`` are blocked, unknown counts as blocked."""
    path = Path(yaml_path)
    meta = _parse_flat_yaml(path)
    try:
        image = path.parent / str(meta["image"])
        resolution = float(meta["resolution"])
        origin = meta["origin"]
        ox, oy = float(origin[0]), float(origin[1])
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ValueError(f"{path}: needs image, resolution and origin [x, y, yaw] ({exc})") from exc
    pixels = _read_pgm(image)
    p = pixels.astype(float) / 255.0
    occ_prob = p if int(meta.get("negate", 0)) else 1.0 - p
    occupied = occ_prob > float(meta.get("occupied_thresh", 0.65))
    free = occ_prob < float(meta.get("free_thresh", 0.196))
    blocked = occupied | ~free
    # Image row 0 is the top of the map; the grid's row 0 is the bottom.
    return GridMap(np.ascontiguousarray(blocked[::-1]), resolution, ox, oy, path.stem)


def _parse_flat_yaml(path: Path) -> dict[str, object]:
    out: dict[str, object] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        key, sep, value = line.partition(":")
        if not sep:
            raise ValueError(f"{path}:{n}: expected 'key: value', got {line!r}")
        value = value.strip()
        try:
            out[key.strip()] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key.strip()] = value
    return out


def _read_pgm(path: Path) -> np.ndarray:
    """A binary (P5) 8-bit PGM as a (rows, cols) uint8 array."""
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while end < len(data) and not data[end : end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    magic, width, height, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic != b"P5" or maxval > 255:
        raise ValueError(f"{path}: only 8-bit binary PGM (P5) is supported, got {magic!r} maxval {maxval}")
    pixels = np.frombuffer(data, dtype=np.uint8, count=width * height, offset=pos + 1)
    return pixels.reshape(height, width)
