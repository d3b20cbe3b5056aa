"""What the kernel knows about processes: parent, process group, start time, and the prctl knobs.

Linux-only details live here so the supervisor reads as policy: ``/proc/<pid>/stat``
tells a process's parent, group and start time (which, with the pid, names a
process uniquely even after pid reuse), and ``prctl`` makes children die with
their supervisor (``PR_SET_PDEATHSIG``) and orphans come back to it
(``PR_SET_CHILD_SUBREAPER``).
"""

from __future__ import annotations

import ctypes
import os
import signal
from dataclasses import dataclass
from pathlib import Path

_PR_SET_PDEATHSIG = 1
_PR_SET_CHILD_SUBREAPER = 36
_PROC = Path("/proc")

try:
    _prctl = ctypes.CDLL(None, use_errno=True).prctl
    _prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
except (OSError, AttributeError):  # not Linux: the supervisor still works, with less care
    _prctl = None


@dataclass(frozen=True)
class ProcInfo:
    """One line of the process table."""

    pid: int
    ppid: int
    pgid: int
    state: str
    #: Start time in clock ticks since boot: (pid, start_ticks) names one process for good.
    start_ticks: int


def info(pid: int) -> ProcInfo | None:
    """The process table entry of ``pid``, or None when there is none (or no /proc)."""
    try:
        text = (_PROC / str(pid) / "stat").read_text()
    except (OSError, ValueError):
        return None
    # The command name is in parentheses and may itself contain spaces or parentheses.
    fields = text[text.rindex(")") + 2 :].split()
    return ProcInfo(pid, int(fields[1]), int(fields[2]), fields[0], int(fields[19]))


def table() -> list[ProcInfo]:
    """Every process this user can see."""
    out = []
    for entry in _PROC.iterdir() if _PROC.is_dir() else ():
        if entry.name.isdigit():
            found = info(int(entry.name))
            if found is not None:
                out.append(found)
    return out


def start_ticks(pid: int) -> int | None:
    found = info(pid)
    return found.start_ticks if found else None


def is_same(pid: int, ticks: int | None) -> bool:
    """Whether ``pid`` is still the process that had ``ticks`` as start time (and is not a zombie)."""
    found = info(pid)
    return found is not None and found.state != "Z" and (ticks is None or found.start_ticks == ticks)


def group_members(pgid: int, since_ticks: int = 0) -> list[ProcInfo]:
    """Living members of process group ``pgid`` started at or after ``since_ticks``."""
    return [p for p in table() if p.pgid == pgid and p.state != "Z" and p.start_ticks >= since_ticks]


def children_of(pid: int) -> list[ProcInfo]:
    return [p for p in table() if p.ppid == pid]


def signal_group(pgid: int, sig: int) -> bool:
    """Send ``sig`` to a whole process group; False when the group is gone."""
    try:
        os.killpg(pgid, sig)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return False


def become_subreaper() -> bool:
    """Make orphaned descendants reparent to this process, so it can reap and stop them."""
    return _prctl is not None and _prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0


def die_with_parent(parent_pid: int) -> None:
    """In a freshly forked child: ask for SIGKILL when the parent dies (and die now if it already has).

    Runs between fork and exec, so it only calls a pre-resolved C function.
    """
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)
