"""Reading the grey-scale images of ROS maps: PGM (P2/P5) and PNG, with numpy only.

``read_image(path)`` returns a ``uint8`` array of shape (rows, cols, channels), row 0 at the top
(as the file stores it). Anything it cannot read raises ``MapError`` naming the file and the reason.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np


class MapError(ValueError):
    """A map file that cannot be used, with the file and the reason."""


#: Most pixels an image may have (the native TOML maps' limit): 5000 x 5000 cells at 5 cm is 250 m square.
#: Checked from the header, before any pixel is read or inflated, so a 20,000 x 20,000 image (or a small
#: PNG that inflates to one) is refused instead of exhausting memory.
MAX_PIXELS = 25_000_000


def _check_size(path: Path, width: int, height: int) -> None:
    if width * height > MAX_PIXELS:
        raise MapError(
            f"{path}: image of {width}x{height} pixels is too large (at most {MAX_PIXELS:,} pixels); "
            "crop it or use a coarser resolution"
        )


def read_image(path: Path) -> np.ndarray:
    data = _read_bytes(path)
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return _read_png(data, path)
    if data[:2] in (b"P5", b"P2"):
        return _read_pgm(data, path)
    raise MapError(f"{path}: not a PGM (P2/P5) or PNG image")


def _read_bytes(path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise MapError(f"{path}: cannot read image: {exc.strerror or exc}") from None


def _pgm_tokens(data: bytes, count: int) -> tuple[list[bytes], int]:
    """The first ``count`` whitespace-separated header tokens (comments skipped) and the offset after them."""
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < count:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if i < len(data) and data[i : i + 1] == b"#":
            while i < len(data) and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        start = i
        while i < len(data) and not data[i : i + 1].isspace() and data[i : i + 1] != b"#":
            i += 1
        if start == i:
            break
        tokens.append(data[start:i])
    return tokens, i


def _read_pgm(data: bytes, path: Path) -> np.ndarray:
    tokens, offset = _pgm_tokens(data, 4)
    try:
        magic, width, height, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    except (IndexError, ValueError):
        raise MapError(f"{path}: bad PGM header (expected magic, width, height, maxval)") from None
    if width < 1 or height < 1 or not 1 <= maxval <= 65535:
        raise MapError(f"{path}: bad PGM size {width}x{height} or maxval {maxval}")
    _check_size(path, width, height)
    count = width * height
    if magic == b"P5":
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        body = data[offset + 1 : offset + 1 + count * dtype.itemsize]
        if len(body) < count * dtype.itemsize:
            raise MapError(f"{path}: PGM pixel data is truncated ({len(body)} of {count * dtype.itemsize} bytes)")
        pixels = np.frombuffer(body, dtype=dtype).astype(np.float64)
    else:
        values = data[offset:].split()
        if len(values) < count:
            raise MapError(f"{path}: PGM has {len(values)} of {count} pixel values")
        pixels = np.array([int(v) for v in values[:count]], dtype=np.float64)
    scaled = np.rint(pixels * (255.0 / maxval)).astype(np.uint8)
    return scaled.reshape(height, width, 1)


_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def _read_png(data: bytes, path: Path) -> np.ndarray:
    pos, idat, palette, trns, header = 8, [], None, None, None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        chunk = data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"PLTE":
            palette = np.frombuffer(chunk, np.uint8).reshape(-1, 3)
        elif kind == b"tRNS":
            trns = np.frombuffer(chunk, np.uint8)
        elif kind == b"IDAT":
            idat.append(chunk)
        elif kind == b"IEND":
            break
    if header is None:
        raise MapError(f"{path}: PNG without IHDR chunk")
    width, height, depth, color, _, _, interlace = header
    if color not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise MapError(f"{path}: unsupported PNG colour type {color} / bit depth {depth}")
    if interlace:
        raise MapError(f"{path}: interlaced PNG is not supported; save it without interlacing")
    if width < 1 or height < 1:
        raise MapError(f"{path}: bad PNG size {width}x{height}")
    _check_size(path, width, height)
    channels = _PNG_CHANNELS[color]
    bits_per_pixel = channels * depth
    stride = (width * bits_per_pixel + 7) // 8
    try:  # never inflate more than the header's size needs
        raw = zlib.decompressobj().decompress(b"".join(idat), height * (stride + 1))
    except zlib.error as exc:
        raise MapError(f"{path}: corrupt PNG data: {exc}") from None
    if len(raw) < height * (stride + 1):
        raise MapError(f"{path}: PNG pixel data is truncated")
    rows = _unfilter(raw, height, stride, max(1, bits_per_pixel // 8), path)
    if depth == 16:
        pixels = (rows.reshape(height, -1).view(">u2") >> 8).astype(np.uint8)[:, : width * channels]
    elif depth == 8:
        pixels = rows[:, : width * channels]
    else:
        bits = np.unpackbits(rows, axis=1).reshape(height, -1, depth)
        weights = (1 << np.arange(depth - 1, -1, -1)).astype(np.uint16)
        values = (bits * weights).sum(axis=2)[:, :width]
        pixels = values.astype(np.uint8) if color == 3 else (values * (255 // ((1 << depth) - 1))).astype(np.uint8)
    pixels = pixels.reshape(height, width, channels)
    if color == 3:
        if palette is None:
            raise MapError(f"{path}: palette PNG without PLTE chunk")
        index = pixels[:, :, 0]
        rgb = palette[np.minimum(index, len(palette) - 1)]
        alpha = np.full(index.shape, 255, np.uint8)
        if trns is not None:
            table = np.full(256, 255, np.uint8)
            table[: len(trns)] = trns
            alpha = table[index]
        pixels = np.dstack([rgb, alpha])
    return pixels


def _unfilter(raw: bytes, height: int, stride: int, bpp: int, path: Path) -> np.ndarray:
    """Undo PNG's per-row filters; Sub and Up vectorised, Average and Paeth byte by byte."""
    buf = np.frombuffer(raw[: height * (stride + 1)], np.uint8).reshape(height, stride + 1)
    out = np.zeros((height, stride), np.uint8)
    prev = np.zeros(stride, np.uint8)
    for r in range(height):
        kind, line = buf[r, 0], buf[r, 1:]
        if kind == 0:
            row = line.copy()
        elif kind == 1:
            row = np.empty(stride, np.uint8)
            for c in range(bpp):
                row[c::bpp] = np.cumsum(line[c::bpp], dtype=np.uint64).astype(np.uint8)
        elif kind == 2:
            row = line + prev
        elif kind in (3, 4):
            row = _unfilter_slow(line, prev, bpp, kind)
        else:
            raise MapError(f"{path}: bad PNG filter type {kind} in row {r}")
        out[r] = row
        prev = row
    return out


def _unfilter_slow(line: np.ndarray, prev: np.ndarray, bpp: int, kind: int) -> np.ndarray:
    row = bytearray(len(line))
    up = prev.tolist()
    for i, x in enumerate(line.tolist()):
        a = row[i - bpp] if i >= bpp else 0
        b = up[i]
        if kind == 3:
            row[i] = (x + ((a + b) >> 1)) & 0xFF
        else:
            c = up[i - bpp] if i >= bpp else 0
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            row[i] = (x + pred) & 0xFF
    return np.frombuffer(bytes(row), np.uint8)
