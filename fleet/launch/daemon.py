"""The supervisor process: runs a run directory's plan until SIGTERM/SIGINT, keeping ``state.json`` current.

``btfleet up`` starts it detached (its own session, so closing the terminal does
not stop the fleet) or runs ``supervise`` in the foreground. Either way it
holds the run directory's lock while alive, adopts orphaned grandchildren
(``PR_SET_CHILD_SUBREAPER``) and stops everything in reverse order on the way out.
A second SIGINT/SIGTERM during the stop skips the rest of the grace period.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from fleet.launch import proctab
from fleet.launch.rundir import RunDir
from fleet.launch.spec import Plan
from fleet.launch.supervisor import Supervisor

#: Where the ``fleet`` package lives, so a bare interpreter can import it (no install needed).
_ROOT = str(Path(__file__).resolve().parents[2])
_BOOT = "import sys; sys.path.insert(0, sys.argv[1]); from fleet.launch.daemon import main; sys.exit(main(sys.argv[2]))"


def daemon_argv(run_dir: Path) -> list[str]:
    """The command line of a detached supervisor for ``run_dir``."""
    return [sys.executable, "-c", _BOOT, _ROOT, str(run_dir)]


class _Host:
    """Glue between a Supervisor, the run directory and the signals of this process."""

    def __init__(self, run: RunDir, plan: Plan, foreground: bool, echo: TextIO | None) -> None:
        self.run, self.plan, self.foreground, self.echo = run, plan, foreground, echo
        self.phase, self.error = "starting", None
        self.asked: str | None = None
        self.started_at = time.time()
        self.ticks = proctab.start_ticks(os.getpid())
        self.sink = open(run.supervisor_log, "a", buffering=1)  # noqa: SIM115 - lives as long as the supervisor
        self.sup = Supervisor(plan.processes, on_event=self.event, on_change=self.save, subreaper=True)
        self._last_save = 0.0

    def event(self, name: str, text: str) -> None:
        line = f"{time.strftime('%H:%M:%S', time.gmtime())} {name}: {text}"
        self.sink.write(line + "\n")
        if self.echo is not None:
            self.echo.write(line + "\n")
            self.echo.flush()

    def state(self) -> dict[str, Any]:
        return {
            "version": 1,
            "fleet": self.plan.name,
            "source": self.plan.source,
            "connect": self.plan.connect,
            "run_dir": str(self.run.path),
            "supervisor": {
                "pid": os.getpid(),
                "start_ticks": self.ticks,
                "started_at": self.started_at,
                "updated_at": time.time(),
                "state": self.phase,
                "error": self.error,
                "foreground": self.foreground,
            },
            "processes": self.sup.status(),
        }

    def save(self) -> None:
        self._last_save = time.monotonic()
        self.run.write_state(self.state())

    def on_signal(self, signum: int, _frame: Any) -> None:
        if self.asked is None:
            self.asked = signal.Signals(signum).name
        else:
            self.sup.hurry()

    def loop(self) -> int:
        self.save()
        while self.asked is None:
            self.sup.poll()
            if self.phase == "starting":
                error = self.sup.startup_error()
                if error:
                    self.phase, self.error = "failed", error
                    self.event("supervisor", f"start-up failed: {error}; stopping everything")
                    break
                if self.sup.all_started():
                    self.phase = "running"
                    self.event("supervisor", f"all {len(self.sup.procs)} processes started")
                    self.save()
            if time.monotonic() - self._last_save > 1.0:
                self.save()  # keeps back-off countdowns and updated_at fresh for `ps`
            time.sleep(0.05)
        if self.asked:
            self.event("supervisor", f"{self.asked}: stopping")
        if self.phase != "failed":
            self.phase = "stopping"
        self.save()
        self.sup.stop(self.plan.stop_grace_s)
        if self.phase != "failed":
            self.phase = "stopped"
        self.event("supervisor", "stopped")
        self.save()
        return 1 if self.phase == "failed" else 0


def supervise(run: RunDir, plan: Plan, foreground: bool = False, echo: TextIO | None = None) -> int:
    """Run ``plan`` until a stop signal; return 0 after a clean stop, 1 after a failed start, 3 if already held."""
    lock = run.acquire()
    if lock is None:
        print(f"another supervisor already holds {run.path}", file=sys.stderr)
        return 3
    host = _Host(run, plan, foreground, echo)
    old = {sig: signal.signal(sig, host.on_signal) for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    try:
        return host.loop()
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        host.sink.close()
        os.close(lock)


def main(run_dir: str) -> int:
    """Entry point of the detached supervisor: ``python -c ... ROOT RUN_DIR``."""
    run = RunDir(run_dir)
    return supervise(run, run.read_plan())
