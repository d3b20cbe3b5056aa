"""The live view of ``btfleet run``: a rich panel on a terminal, plain lines otherwise.

It shows tasks done/total, simulated time, the speed factor and help calls. The speed factor is the
summary's ``sim_over_wall``: simulated seconds over the wall seconds since every robot registered.
Without a terminal (CI, a pipe, a log file) it prints one plain line every few wall seconds and whenever
the number of finished tasks changes, so a log stays short and readable.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from fleet.run.runner import RunState
from fleet.run.summary import sim_over_wall

PLAIN_EVERY_S = 5.0


def _figures(state: RunState) -> dict[str, float | int | str]:
    obs = state.observer
    t = obs.t if obs else 0.0
    wall = state.wall_s
    return {
        "phase": state.phase,
        "done": obs.done() if obs else 0,
        "failed": obs.failed() if obs else 0,
        "total": state.total_tasks,
        "t": t,
        "wall": wall,
        "speed": sim_over_wall(t, state.run_wall_s),
        "help": obs.help_episodes if obs else 0,
        "robots": len(obs.registered) if obs else 0,
    }


class PlainProgress:
    """One line per change of finished tasks, and at least every ``PLAIN_EVERY_S`` wall seconds."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stdout
        self._last = 0.0
        self._last_key: tuple = ()

    def line(self, text: str) -> None:
        print(text, file=self.stream, flush=True)

    def update(self, state: RunState) -> None:
        f = _figures(state)
        key = (f["phase"], f["done"], f["failed"])
        now = time.monotonic()
        if key == self._last_key and now - self._last < PLAIN_EVERY_S:
            return
        self._last, self._last_key = now, key
        self.line(
            f"[{f['wall']:6.1f}s] {f['phase']}: tasks {f['done']}/{f['total']} done, {f['failed']} failed; "
            f"sim {f['t']:.1f} s ({f['speed']:.1f}x); robots {f['robots']}; help calls {f['help']}"
        )

    def close(self) -> None:
        pass


class RichProgress:
    """A rich Live panel, refreshed a few times a second; process messages print above it."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.live import Live

        self.console = Console()
        self.live = Live(console=self.console, refresh_per_second=4, transient=True)
        self.live.start()
        self._last = 0.0

    def line(self, text: str) -> None:
        self.console.print(text, markup=False, highlight=False)

    def update(self, state: RunState) -> None:
        now = time.monotonic()
        if now - self._last < 0.25:
            return
        self._last = now
        from rich.progress_bar import ProgressBar
        from rich.table import Table

        f = _figures(state)
        grid = Table.grid(padding=(0, 2))
        grid.add_column(style="bold")
        grid.add_column()
        total = max(int(f["total"]), 1)
        grid.add_row("phase", str(f["phase"]))
        grid.add_row("tasks", f"{f['done']}/{f['total']} done, {f['failed']} failed")
        grid.add_row("", ProgressBar(total=total, completed=int(f["done"]) + int(f["failed"]), width=40))
        grid.add_row("simulated", f"{f['t']:.1f} s")
        grid.add_row("speed", f"{f['speed']:.1f}x since every robot registered ({f['wall']:.1f} s wall in all)")
        grid.add_row("robots", str(f["robots"]))
        grid.add_row("help calls", str(f["help"]))
        self.live.update(grid)

    def close(self) -> None:
        self.live.stop()


def make(mode: str = "auto"):
    """``rich`` on a terminal (``auto``), ``plain`` lines, or ``rich`` forced."""
    if mode == "rich" or (mode == "auto" and sys.stdout.isatty()):
        try:
            return RichProgress()
        except ImportError:
            pass
    return PlainProgress()
