"""Keeping the robot process small: fewer glibc malloc arenas, and freed heap handed back to the OS.

Planning and bidding allocate large temporary numpy arrays; glibc keeps freed memory in its arenas
(one per thread that ever allocated, Zenoh runs several), so RSS grows to the high-water mark and stays
there. ``limit_arenas`` (before Zenoh starts its threads) and ``trim`` (after a burst of planning) keep
the resident set near what is really in use. Both are no-ops where glibc is not available.
"""

from __future__ import annotations

import ctypes
import ctypes.util

_M_ARENA_MAX = -8


def _libc():
    try:
        name = ctypes.util.find_library("c")
        lib = ctypes.CDLL(name) if name else None
        return lib if lib is not None and hasattr(lib, "malloc_trim") else None
    except OSError:
        return None


_LIBC = _libc()


def limit_arenas(n: int = 2) -> bool:
    """At most ``n`` malloc arenas for the whole process; call before other threads start."""
    return bool(_LIBC is not None and _LIBC.mallopt(_M_ARENA_MAX, n))


def trim() -> bool:
    """Give freed heap memory back to the OS; True if some was released."""
    return bool(_LIBC is not None and _LIBC.malloc_trim(0))


def rss_mb() -> float:
    """This process's resident set size in MB (0 where /proc is not available)."""
    return _status_mb("VmRSS:")


def peak_mb() -> float:
    """This process's peak resident set size so far in MB (0 where /proc is not available)."""
    return _status_mb("VmHWM:")


def _status_mb(field: str) -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0
