"""Map loading (ROS map_server YAML + PGM/PNG, native TOML, built-in paper) and grid merging."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from tests.world_server.conftest import ARENA, shared_maps
from world_server import grid as gridlib
from world_server.images import read_image
from world_server.maps import MapError, load_map


def _paint(rects, shape):
    out = np.zeros(shape, bool)
    for c0, r0, c1, r1 in rects:
        assert not out[r0:r1, c0:c1].any(), "rectangles must not overlap"
        out[r0:r1, c0:c1] = True
    return out


@pytest.mark.parametrize("seed", range(5))
def test_merged_rectangles_cover_exactly_the_occupied_cells(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((40, 60)) < 0.3
    mask[5:20, 10:30] = True  # a block becomes few rectangles
    rects = gridlib.merge_cells(mask)
    assert np.array_equal(_paint(rects, mask.shape), mask)
    assert len(rects) < mask.sum()


@pytest.mark.parametrize(
    ("name", "size", "origin", "cells_per_rect"),
    [("warehouse", (30.18, 50.22), (-15.1, -25.0), 100), ("depot", (30.2, 15.35), (0.0, 0.0), 4)],
)
def test_ros_maps_extents_and_few_bodies(name, size, origin, cells_per_rect):
    wmap = load_map(shared_maps() / f"{name}.yaml")
    assert wmap.size == pytest.approx(size)
    assert wmap.origin == pytest.approx(origin)
    blocked = (wmap.grid == 100) | (wmap.grid == -1)
    # The depot's thin diagonal walls merge least; the warehouse's blocks merge well.
    assert len(wmap.rects) < blocked.sum() / cells_per_rect, "occupied cells must merge into few rectangles"
    res = wmap.resolution
    cells = [
        (
            round((x0 - origin[0]) / res),
            round((y0 - origin[1]) / res),
            round((x1 - origin[0]) / res),
            round((y1 - origin[1]) / res),
        )
        for x0, y0, x1, y1 in wmap.rects
    ]
    assert np.array_equal(_paint(cells, blocked.shape), blocked)


def test_warehouse_grey_shelves_are_unknown_and_block():
    wmap = load_map(shared_maps() / "warehouse.yaml")
    values, counts = np.unique(wmap.grid, return_counts=True)
    assert set(values.tolist()) == {-1, 0, 100}
    assert dict(zip(values.tolist(), counts.tolist(), strict=True))[-1] > 100_000


def _pgm(path, pixels: np.ndarray) -> None:
    h, w = pixels.shape
    path.write_bytes(b"P5\n# test\n%d %d\n255\n" % (w, h) + pixels.astype(np.uint8).tobytes())


def _yaml(path, image, **extra) -> None:
    fields = {"image": image, "resolution": 0.5, "origin": "[1.0, 2.0, 0.0]", "occupied_thresh": 0.65}
    fields |= {"free_thresh": 0.196, "negate": 0, **extra}
    path.write_text("".join(f"{k}: {v}  # comment\n" for k, v in fields.items()))


# Top row first, as in the image: black (occupied), white (free), grey 205 (unknown), 128 (mid).
PIXELS = np.array([[0, 255, 205, 128], [255, 255, 255, 0]], np.uint8)


@pytest.mark.parametrize(
    ("mode", "negate", "top_row"),
    [
        ("trinary", 0, [100, 0, -1, -1]),
        ("scale", 0, [100, 0, 0, 67]),
        ("trinary", 1, [0, 100, 100, -1]),
        ("raw", 0, [0, -1, -1, -1]),
    ],
)
def test_ros_modes_and_negate(tmp_path, mode, negate, top_row):
    _pgm(tmp_path / "m.pgm", PIXELS)
    _yaml(tmp_path / "m.yaml", "m.pgm", mode=mode, negate=negate)
    wmap = load_map(tmp_path / "m.yaml")
    assert wmap.origin == (1.0, 2.0) and wmap.size == (2.0, 1.0)
    assert wmap.grid[1].tolist() == top_row  # image row 0 is the grid's top row
    if mode == "trinary" and not negate:
        assert wmap.grid[0].tolist() == [0, 0, 0, 100]


def test_unknown_blocks_unless_marked_free(tmp_path):
    _pgm(tmp_path / "m.pgm", np.full((4, 4), 205, np.uint8))
    _yaml(tmp_path / "m.yaml", "m.pgm")
    assert load_map(tmp_path / "m.yaml").rects == [(1.0, 2.0, 3.0, 4.0)]
    _yaml(tmp_path / "f.yaml", "m.pgm", unknown_is_free="true")
    assert load_map(tmp_path / "f.yaml").rects == []


def _png(path, rows: np.ndarray, filters: list[int]) -> None:
    """A greyscale PNG whose rows use the given filter types (0 none, 1 sub, 2 up, 3 average, 4 paeth)."""
    raw, prev = b"", np.zeros(rows.shape[1], int)
    for row, kind in zip(rows.astype(int), filters, strict=True):
        out = []
        for i, x in enumerate(row):
            a, b, c = (row[i - 1] if i else 0), prev[i], (prev[i - 1] if i else 0)
            p = a + b - c
            paeth = (
                a if abs(p - a) <= abs(p - b) and abs(p - a) <= abs(p - c) else (b if abs(p - b) <= abs(p - c) else c)
            )
            pred = [0, a, b, (a + b) // 2, paeth][kind]
            out.append((x - pred) % 256)
        raw += bytes([kind, *out])
        prev = row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", rows.shape[1], rows.shape[0], 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    )


def test_png_maps_decode_every_filter(tmp_path):
    rng = np.random.default_rng(3)
    rows = rng.integers(0, 256, (5, 9)).astype(np.uint8)
    _png(tmp_path / "m.png", rows, [0, 1, 2, 3, 4])
    assert np.array_equal(read_image(tmp_path / "m.png")[:, :, 0], rows)
    _png(tmp_path / "p.png", PIXELS, [1, 4])
    _yaml(tmp_path / "p.yaml", "p.png")
    assert load_map(tmp_path / "p.yaml").grid[1].tolist() == [100, 0, -1, -1]


def test_paper_map_has_two_stations_and_detour_forcing_walls():
    wmap = load_map("paper")
    assert wmap.size == (50.0, 50.0) and [s.id for s in wmap.stations] == ["s1", "s2"]
    assert all(len(s.docks) == 3 for s in wmap.stations)
    (x0, y0), (x1, y1) = wmap.stations[0].pose[:2], wmap.stations[1].pose[:2]
    line = [(x0 + (x1 - x0) * f, y0 + (y1 - y0) * f) for f in np.linspace(0, 1, 500)]
    hits = {wmap.grid[int(y / wmap.resolution), int(x / wmap.resolution)] for x, y in line}
    assert 100 in hits, "the straight line between the stations must be blocked"
    assert len(wmap.rects) + len(wmap.polygons) <= 10 and wmap.zones[0].obstacle.count == 4


def test_native_toml_map(tmp_path):
    arena = load_map(ARENA)
    assert arena.size == (20.0, 10.0) and arena.params.battery.capacity_wh == 0.2
    assert arena.stations[0].docks == [(3.5, 8.0)] and arena.spawns == [(1.0, 1.0, 0.0)]
    assert arena.params.sensors.rays == 180 and arena.params.world.dt == 0.05
    (tmp_path / "m.toml").write_text(
        "bounds = [0, 0, 10, 10]\nresolution = 0.5\nobstacles = [{ polygon = [[2, 2], [6, 2], [2, 6]] }]\n"
        'stations = [{ id = "a", pose = [8, 8, 0], dock_points = [[9, 9]] }]\n'
    )
    tri = load_map(tmp_path / "m.toml")
    assert tri.grid[4, 4] == 100 and tri.grid[8, 8] == 0 and tri.stations[0].docks == [(9.0, 9.0)]
    (tmp_path / "s.toml").write_text(
        f'base = "{shared_maps() / "depot.yaml"}"\nspawns = [[2, 2, 0]]\n[battery]\nhealth = 0.5\n'
    )
    over = load_map(tmp_path / "s.toml")
    assert over.size == pytest.approx((30.2, 15.35)) and over.params.battery.health == 0.5 and over.rects


@pytest.mark.parametrize(
    ("text", "complaint"),
    [
        ("bounds = [0, 0, 10]\n", "bounds: expected 4 numbers"),
        ("bounds = [0, 0, 10, 10]\nwals = []\n", "unknown key(s) wals"),
        ("bounds = [0, 0, 10, 10]\nobstacles = [{ rect = [5, 5, 1, 1] }]\n", "needs x1 > x0"),
        ('bounds = [0, 0, 10, 10]\nstations = [{ id = "s", pose = [20, 5, 0] }]\n', "outside the map bounds"),
        ("bounds = [0, 0, 10, 10]\n[battery]\nhealth = 2.0\n", "health = 2.0: must be at most 1"),
        ("bounds = [0, 0, 10, 10]\n[world]\ndtt = 1\n", "unknown key(s) dtt"),
        ("bounds = [0, 0, 10, 10\n", "not valid TOML"),
    ],
)
def test_bad_native_maps_are_refused_with_the_reason(tmp_path, text, complaint):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(MapError, match=r"bad\.toml") as info:
        load_map(tmp_path / "bad.toml")
    assert complaint in str(info.value)


def test_bad_ros_maps_and_names_are_refused(tmp_path):
    with pytest.raises(MapError, match="unknown map 'nowhere'"):
        load_map("nowhere")
    (tmp_path / "m.yaml").write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match=r"missing\.pgm: cannot read image"):
        load_map(tmp_path / "m.yaml")
    (tmp_path / "m.pgm").write_bytes(b"P5\n4 4\n255\n\x00\x00")
    (tmp_path / "t.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fuzzy\n")
    with pytest.raises(MapError, match="mode 'fuzzy'"):
        load_map(tmp_path / "t.yaml")
    (tmp_path / "u.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapError, match="truncated"):
        load_map(tmp_path / "u.yaml")


def test_occupancy_grid_message_is_complete():
    wmap = load_map("paper")
    msg = gridlib.to_occupancy_grid(wmap)
    assert msg.info.width == 500 and msg.info.height == 500 and msg.info.resolution == 0.1
    assert np.array_equal(gridlib.grid_array(msg), wmap.grid)
    assert [s.id for s in msg.stations] == ["s1", "s2"] and len(msg.stations[0].docks) == 3
    assert math.isclose(msg.stations[1].pose.theta, math.pi, abs_tol=1e-6)
    assert gridlib.to_occupancy_grid(wmap, include_grid=False).data == b""
