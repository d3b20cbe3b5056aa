"""A poll-driven supervisor for a group of OS processes: start in order, restart with back-off, stop cleanly.

It knows nothing of robots or stations: it runs ``ProcessSpec`` argv lists. Each
child gets its own session and process group (so a signal reaches its whole
subtree), writes stdout and stderr straight to its log file (so it never blocks
on a pipe the supervisor forgot to read), and gets ``PR_SET_PDEATHSIG`` so it
dies if the supervisor is killed. The caller owns the loop: call ``poll()``
every ~0.1 s, and ``stop()`` at the end. Spawn from the main thread: the
death signal follows the thread that forked.

States: pending (waiting for what it is ``after``), starting (running, not yet
ready), running, backoff (waiting to restart), stopping, stopped, exited
(status 0, not restarted), failed.
"""

from __future__ import annotations

import functools
import os
import signal
import socket
import subprocess
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fleet.launch import proctab
from fleet.launch.spec import ProcessSpec
from protocol.transport import EXIT_CONFIG

LIVE_STATES = ("starting", "running", "stopping")
_READY_TAIL = 4096


@dataclass
class Proc:
    """The supervisor's record of one process across its restarts."""

    spec: ProcessSpec
    state: str = "pending"
    popen: subprocess.Popen | None = None
    pid: int | None = None
    start_ticks: int | None = None
    started_at: float | None = None  # wall clock, for uptime shown in another terminal
    started_mono: float = 0.0
    restarts: int = 0
    streak: int = 0
    exit_code: int | None = None
    reason: str = ""
    ever_ready: bool = False
    next_start: float = 0.0
    _scan_pos: int = 0
    _scan_tail: bytes = b""
    _next_probe: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def status(self) -> dict[str, Any]:
        """JSON-ready view, as ``state.json`` stores it."""
        return {
            "name": self.spec.name,
            "group": self.spec.group,
            "state": self.state,
            "pid": self.pid,
            "pgid": self.pid,
            "start_ticks": self.start_ticks,
            "started_at": self.started_at,
            "restarts": self.restarts,
            "exit_code": self.exit_code,
            "reason": self.reason,
            "alive": self.spec.alive,
            "log": self.spec.log,
            "stage": self.spec.stage,
            "next_start_in": round(max(0.0, self.next_start - time.monotonic()), 3)
            if self.state == "backoff"
            else None,
        }


def last_words(lines: list[str]) -> str:
    """The line of a log's tail that says why its process stopped: the last ``error:`` or ``...Error:`` line,
    else the last line it wrote (the supervisor's own ``--- btfleet:`` lines left out)."""
    said = [ln.strip() for ln in lines if ln.strip() and not ln.startswith("--- btfleet:")]
    return next((ln for ln in reversed(said) if ln.startswith("error:") or "Error:" in ln), said[-1] if said else "")


#: Lines of a log a crash report quotes.
LOG_TAIL_LINES = 15


def log_tail(path: str | Path, lines: int = LOG_TAIL_LINES) -> list[str]:
    """The last ``lines`` lines of a log file (of its last 16 KiB), or none when it cannot be read."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 16384))
            text = f.read().decode(errors="replace")
    except OSError:
        return []
    return text.splitlines()[-lines:]


def _describe(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


class Supervisor:
    """Start, watch, restart and stop a set of processes described by ``ProcessSpec``s.

    ``on_event(name, text)`` hears every start, exit, restart and stop; ``on_change()``
    is called whenever a state changed (the daemon writes ``state.json`` then).
    With ``subreaper=True`` (a process that supervises nothing else) orphaned
    grandchildren are adopted, reaped and stopped too.
    """

    def __init__(
        self,
        specs: Iterable[ProcessSpec],
        *,
        env: Mapping[str, str] | None = None,
        on_event: Callable[[str, str], None] | None = None,
        on_change: Callable[[], None] | None = None,
        pdeathsig: bool = True,
        subreaper: bool = False,
    ) -> None:
        self.procs: dict[str, Proc] = {}
        for spec in specs:
            if spec.name in self.procs:
                raise ValueError(f"duplicate process name {spec.name!r}")
            self.procs[spec.name] = Proc(spec)
        for proc in self.procs.values():
            missing = [d for d in proc.spec.after if d not in self.procs]
            if missing:
                raise ValueError(f"process {proc.spec.name!r} waits for unknown {', '.join(missing)}")
        self.env = dict(os.environ if env is None else env)
        self.on_event = on_event or (lambda name, text: None)
        self.on_change = on_change or (lambda: None)
        self.pdeathsig = pdeathsig
        self.subreaper = subreaper and proctab.become_subreaper()
        self.stopping = False
        self._hurry = False

    # -- queries ---------------------------------------------------------------
    def status(self) -> list[dict[str, Any]]:
        return [p.status() for p in self.procs.values()]

    def all_started(self) -> bool:
        """Every process has been ready at least once (or has finished)."""
        return all(p.ever_ready or p.state == "exited" for p in self.procs.values())

    def startup_error(self) -> str | None:
        """Why start-up cannot complete: a process that failed before it was ever ready, or one stuck behind it."""
        for p in self.procs.values():
            if p.state == "failed" and not p.ever_ready:
                return f"{p.spec.name} failed to start: {p.reason}"
        for p in self.procs.values():
            if p.state == "pending":
                dead = [d for d in p.spec.after if self.procs[d].state == "failed"]
                if dead:
                    return f"{p.spec.name} cannot start: {', '.join(dead)} failed ({self.procs[dead[0]].reason})"
        return None

    def pids(self) -> list[int]:
        return [p.pid for p in self.procs.values() if p.pid is not None and p.state in LIVE_STATES]

    # -- the loop step -----------------------------------------------------------
    def poll(self) -> None:
        """One non-blocking step: notice exits, restart what is due, start what may start, check readiness."""
        now = time.monotonic()
        changed = False
        for p in self.procs.values():
            if p.popen is not None and p.state in LIVE_STATES:
                code = p.popen.poll()
                if code is not None:
                    self._exited(p, code, now)
                    changed = True
        if not self.stopping:
            for p in self.procs.values():
                if (p.state == "backoff" and now >= p.next_start) or (p.state == "pending" and self._deps_ready(p)):
                    self._spawn(p)
                    changed = True
                elif p.state == "starting":
                    changed |= self._check_ready(p, now)
        if self.subreaper:
            self._reap_orphans()
        if changed:
            self.on_change()

    def wait_started(self, timeout: float, interval: float = 0.05) -> str | None:
        """Poll until every process is ready; return the start-up error, or a timeout message, or None."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.poll()
            error = self.startup_error()
            if error or self.all_started():
                return error
            time.sleep(interval)
        waiting = [p.spec.name for p in self.procs.values() if not p.ever_ready and p.state != "exited"]
        return f"not ready after {timeout:g} s: {', '.join(waiting)}"

    # -- starting ----------------------------------------------------------------
    def _deps_ready(self, p: Proc) -> bool:
        for dep in p.spec.after:
            d = self.procs[dep]
            if not ((d.state == "running" and d.ever_ready) or d.state == "exited"):
                return False
        return True

    def _spawn(self, p: Proc) -> None:
        spec = p.spec
        again = p.state == "backoff"
        log_path = Path(spec.log)
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, "ab") as log:
            stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime())
            note = f" (restart {p.restarts + 1})" if again else ""
            log.write(f"--- btfleet: starting {spec.name}{note} at {stamp}Z: {' '.join(spec.argv)}\n".encode())
            log.flush()
            p._scan_pos, p._scan_tail = log.tell(), b""
            try:
                p.popen = subprocess.Popen(
                    spec.argv,
                    cwd=spec.cwd,
                    env={**self.env, **spec.env},
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                    preexec_fn=functools.partial(proctab.die_with_parent, os.getpid()) if self.pdeathsig else None,
                )
            except OSError as exc:
                log.write(f"--- btfleet: cannot start {spec.name}: {exc}\n".encode())
                p.popen, p.pid = None, None
                if again:
                    p.restarts += 1
                p.started_mono = time.monotonic()
                self._after_exit(p, 127, f"cannot start: {exc.strerror or exc}", time.monotonic())
                return
        if again:
            p.restarts += 1
        p.pid = p.popen.pid
        p.start_ticks = proctab.start_ticks(p.pid)
        p.started_at, p.started_mono = time.time(), time.monotonic()
        p.exit_code, p.reason = None, ""
        p.state = "starting" if spec.ready else "running"
        if spec.ready is None:
            p.ever_ready = True
        self.on_event(spec.name, f"started pid {p.pid}" + (f" (restart {p.restarts})" if again else ""))

    def _check_ready(self, p: Proc, now: float) -> bool:
        ready = p.spec.ready
        assert ready is not None
        if ready.line is not None:
            ok = self._log_has(p, ready.line)
        elif now >= p._next_probe:
            p._next_probe = now + 0.1
            host, _, port = ready.tcp.rpartition(":")
            try:
                with socket.create_connection((host.strip("[]"), int(port)), timeout=0.2):
                    ok = True
            except OSError:
                ok = False
        else:
            ok = False
        if ok:
            p.state, p.ever_ready = "running", True
            self.on_event(p.spec.name, f"ready after {now - p.started_mono:.2f} s")
            return True
        if now - p.started_mono > ready.timeout_s:
            what = f"line {ready.line!r}" if ready.line is not None else f"tcp {ready.tcp}"
            self.on_event(p.spec.name, f"not ready after {ready.timeout_s:g} s (waited for {what}); killing it")
            proctab.signal_group(p.pid, signal.SIGKILL)
            code = p.popen.wait()
            self._after_exit(p, code, f"not ready after {ready.timeout_s:g} s (waited for {what})", now)
            return True
        return False

    def _log_has(self, p: Proc, text: str) -> bool:
        try:
            with open(p.spec.log, "rb") as f:
                f.seek(p._scan_pos)
                chunk = f.read()
        except OSError:
            return False
        p._scan_pos += len(chunk)
        window = p._scan_tail + chunk
        p._scan_tail = window[-_READY_TAIL:]
        return text.encode() in window

    # -- exits and restarts ------------------------------------------------------
    def _exited(self, p: Proc, code: int, now: float) -> None:
        # Whatever the process left in its group goes with it, so a restart never doubles up.
        proctab.signal_group(p.pid, signal.SIGKILL)
        if self.stopping or p.state == "stopping":
            p.state, p.exit_code = "stopped", code
            self.on_event(p.spec.name, f"stopped ({_describe(code)})")
            return
        self._after_exit(p, code, _describe(code), now)

    def _after_exit(self, p: Proc, code: int, reason: str, now: float) -> None:
        spec = p.spec
        p.exit_code, p.reason = code, reason
        if now - p.started_mono >= spec.backoff_reset_s and p.ever_ready:
            p.streak = 0
        failure = code != 0
        wanted = spec.restart == "always" or (spec.restart == "on-failure" and failure)
        if wanted and code == EXIT_CONFIG:  # an endpoint in use, say: the same command would fail again
            said = last_words(log_tail(spec.log))
            p.state = "failed"
            p.reason = f"{reason} (a configuration error: not restarted)" + (f": {said}" if said else "")
            self.on_event(spec.name, p.reason)
        elif wanted and p.streak < spec.max_restarts:
            p.streak += 1
            delay = spec.backoff_delay(p.streak)
            p.state, p.next_start = "backoff", now + delay
            self.on_event(spec.name, f"{reason}; restarting in {delay:.2f} s ({p.streak}/{spec.max_restarts})")
        elif wanted:
            p.state = "failed"
            p.reason = f"{reason}; gave up after {spec.max_restarts} restarts in a row"
            self.on_event(spec.name, p.reason)
        else:
            p.state = "failed" if failure else "exited"
            self.on_event(spec.name, reason)

    def _reap_orphans(self) -> None:
        ours = {p.pid for p in self.procs.values() if p.popen is not None and p.popen.returncode is None}
        for child in proctab.children_of(os.getpid()):
            if child.pid not in ours and child.state == "Z":
                try:
                    os.waitpid(child.pid, os.WNOHANG)
                except ChildProcessError:
                    pass

    # -- stopping ----------------------------------------------------------------
    def hurry(self) -> None:
        """Cut the grace period short: a second Ctrl-C."""
        self._hurry = True

    def stop(self, grace_s: float = 5.0) -> None:
        """Stop everything: stage by stage in reverse start order, SIGTERM, then SIGKILL after ``grace_s``."""
        self.stopping = True
        for p in self.procs.values():
            if p.state in ("pending", "backoff"):
                p.state = "stopped"
        self.on_change()
        for stage in sorted({p.spec.stage for p in self.procs.values()}, reverse=True):
            batch = [p for p in self.procs.values() if p.spec.stage == stage and p.state in LIVE_STATES]
            if batch:
                self._stop_batch(batch, grace_s)
                self.on_change()
        if self.subreaper:
            self._stop_orphans(grace_s)
        self.on_change()

    def _stop_batch(self, batch: list[Proc], grace_s: float) -> None:
        for p in batch:
            p.state = "stopping"
            proctab.signal_group(p.pid, signal.SIGTERM)
            self.on_event(p.spec.name, "stopping (SIGTERM)")
        deadline = time.monotonic() + grace_s
        left = batch
        while left and time.monotonic() < deadline and not self._hurry:
            time.sleep(0.05)
            left = self._still_running(left)
        for p in self._still_running(left):
            self.on_event(p.spec.name, f"still running after {grace_s:g} s: SIGKILL")
            proctab.signal_group(p.pid, signal.SIGKILL)
        for p in batch:
            code = p.popen.wait()
            p.state, p.exit_code = "stopped", code
            self.on_event(p.spec.name, f"stopped ({_describe(code)})")
        # Zombies of the group die with the leader's SIGKILL; wait (briefly) until the kernel agrees.
        end = time.monotonic() + 2.0
        while self._still_running(batch) and time.monotonic() < end:
            time.sleep(0.02)

    def _still_running(self, procs: list[Proc]) -> list[Proc]:
        groups = {info.pgid for info in proctab.table() if info.state != "Z"}
        return [p for p in procs if p.popen.poll() is None or p.pid in groups]

    def _stop_orphans(self, grace_s: float) -> None:
        """Adopted grandchildren that left their group: SIGTERM, then SIGKILL."""
        orphans = [c.pid for c in proctab.children_of(os.getpid()) if c.state != "Z"]
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in orphans:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + (grace_s if sig == signal.SIGTERM else 2.0)
            while time.monotonic() < end:
                self._reap_orphans()
                orphans = [c.pid for c in proctab.children_of(os.getpid()) if c.state != "Z"]
                if not orphans:
                    return
                time.sleep(0.05)
