"""What ``btfleet run`` reads of its children in /proc: each robot's peak resident set and every child's
CPU time, to show where a run's time and memory go (wall-clock figures, kept apart in the summary)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from fleet.launch.supervisor import Proc


def peak_rss_mb(pid: int | None) -> float | None:
    """VmHWM of ``pid`` (its peak resident set), in MB."""
    if pid is None:
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def cpu_s(pid: int | None) -> float | None:
    """User + system CPU seconds of ``pid`` so far."""
    if pid is None:
        return None
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
        fields = text[text.rindex(")") + 2 :].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class Sampler:
    """Peak RSS by robot id (``rss``) and CPU seconds by process name (``cpu``), sampled while they run.

    VmHWM only grows, and a sample is kept after the process is gone, so a robot that dies still counts.
    """

    def __init__(self) -> None:
        self.rss: dict[str, float] = {}
        self.cpu: dict[str, float] = {}

    def sample(self, procs: Iterable[tuple[str, Proc]]) -> None:
        for stage, p in procs:
            if p.state not in ("running", "starting"):
                continue
            cpu = cpu_s(p.pid)
            if cpu is not None:
                self.cpu[p.spec.name] = round(cpu, 2)
            if stage == "robots":
                mb = peak_rss_mb(p.pid)
                if mb is not None:
                    rid = p.spec.name.split("@", 1)[1]
                    self.rss[rid] = max(self.rss.get(rid, 0.0), round(mb, 1))
