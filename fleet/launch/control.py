"""What ``up``, ``ps``, ``logs`` and ``down`` do, without the command-line dressing.

Each works from the run directory alone, so any terminal can drive a fleet
that another one started. ``down`` asks the supervisor to stop (SIGTERM) and,
should the supervisor itself be gone, stops the processes its state names,
checking each pid's start time so a reused pid is never signalled.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fleet.launch import proctab
from fleet.launch.daemon import daemon_argv
from fleet.launch.rundir import RunDir
from fleet.launch.spec import Plan

LIVE = ("starting", "running", "stopping")


class ControlError(RuntimeError):
    """A command that cannot do what was asked, with the reason."""


def find_run_dir(run_dir: Path | None, base: Path | None = None) -> RunDir:
    """The run directory given, or the only one under ``./runs`` that has a state."""
    if run_dir is not None:
        run = RunDir(run_dir)
        if not run.exists():
            raise ControlError(f"{run.path} is not a run directory (no plan.json or state.json)")
        return run
    runs = (base or Path.cwd()) / "runs"
    found = sorted(p for p in runs.glob("*") if (p / "state.json").exists() or (p / "plan.json").exists())
    if len(found) == 1:
        return RunDir(found[0])
    if not found:
        raise ControlError(f"no run directory under {runs}: give --run-dir DIR (or run `btfleet up FLEET.toml`)")
    names = ", ".join(str(p) for p in found)
    raise ControlError(f"several run directories under {runs} ({names}): choose one with --run-dir DIR")


def supervisor_pid(state: dict[str, Any] | None) -> int | None:
    """The supervisor's pid if that very process is alive."""
    if not state:
        return None
    sup = state.get("supervisor", {})
    pid = sup.get("pid")
    return pid if pid and proctab.is_same(pid, sup.get("start_ticks")) else None


# -- up ----------------------------------------------------------------------------
def start_detached(plan: Plan, timeout: float | None = None) -> dict[str, Any]:
    """Write the plan, start a detached supervisor and wait until it reports running or failed."""
    run = RunDir(plan.run_dir)
    if run.supervised():
        raise ControlError(f"{run.path} is already supervised (pid {_holder(run)}): `btfleet down` it first")
    run.write_plan(plan)
    run.state_file.unlink(missing_ok=True)
    with open(run.supervisor_log, "ab") as log:
        daemon = subprocess.Popen(
            daemon_argv(run.path),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            close_fds=True,
        )
    if timeout is None:
        waits = [(p.ready.timeout_s if p.ready else 1.0) for p in plan.processes]
        timeout = 10.0 + sum(waits)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = run.read_state()
        if state and state["supervisor"]["pid"] == daemon.pid and state["supervisor"]["state"] != "starting":
            if state["supervisor"]["state"] in ("stopping", "stopped", "failed"):
                daemon.wait(timeout=max(1.0, plan.stop_grace_s * (1 + len(plan.processes))))
                state = run.read_state() or state
            return state
        code = daemon.poll()
        if code is not None:
            tail = "".join(tail_lines(run.supervisor_log, 10))
            raise ControlError(f"the supervisor exited with status {code} before starting:\n{tail}")
        time.sleep(0.05)
    # Not ready in time: leave nothing behind.
    daemon.send_signal(signal.SIGTERM)
    daemon.wait(timeout=plan.stop_grace_s * (1 + len(plan.processes)) + 5)
    raise ControlError(f"the fleet did not finish starting within {timeout:g} s; stopped it (see {run.supervisor_log})")


def _holder(run: RunDir) -> str:
    try:
        return run.lock_file.read_text().strip() or "?"
    except OSError:
        return "?"


# -- ps ----------------------------------------------------------------------------
def status(run: RunDir, liveliness: bool = True, timeout: float = 1.0) -> dict[str, Any]:
    """The state file, checked against the process table, with liveliness tokens when the fleet has a router."""
    state = run.read_state()
    if state is None:
        raise ControlError(f"{run.path} has no state.json yet: the fleet was never started here")
    alive_sup = supervisor_pid(state) is not None and run.supervised()
    state["supervisor"]["alive"] = alive_sup
    now = time.time()
    for proc in state["processes"]:
        if proc["state"] in LIVE and not proctab.is_same(proc["pid"], proc["start_ticks"]):
            proc["state"] = "lost"  # the state says running but the process is gone: the supervisor died too
        up = proc["state"] in ("starting", "running") and proc.get("started_at")
        proc["uptime_s"] = round(now - proc["started_at"], 1) if up else None
        proc["liveliness"] = None
    tokens: set[str] = set()
    if liveliness and state.get("connect") and alive_sup:
        from fleet.launch.liveliness import query

        found = query(state["fleet"], state["connect"], timeout)
        state["liveliness_error"] = found.error
        tokens = found.tokens
        if found.error is None:
            for proc in state["processes"]:
                if proc.get("alive"):
                    proc["liveliness"] = proc["alive"] in tokens
        claimed = {p["alive"] for p in state["processes"] if p.get("alive")}
        state["other_tokens"] = sorted(tokens - claimed)
    return state


# -- logs --------------------------------------------------------------------------
def tail_lines(path: Path, count: int) -> list[str]:
    """The last ``count`` lines of a file (reads from the end, so a large log costs little)."""
    if count <= 0:
        return []
    try:
        with open(path, "rb") as f:
            end = f.seek(0, os.SEEK_END)
            data = b""
            while end > 0 and data.count(b"\n") <= count:
                start = max(0, end - 65536)
                f.seek(start)
                data = f.read(end - start) + data
                end = start
    except OSError:
        return []
    return data.decode(errors="replace").splitlines(keepends=True)[-count:]


def follow(path: Path, run: RunDir, poll: float = 0.2) -> Iterator[str]:
    """New text of ``path`` as it is written; ends once the fleet has stopped and the file stopped growing."""
    pos = path.stat().st_size if path.exists() else 0
    while True:
        try:
            size = path.stat().st_size
        except OSError:
            size = 0
        if size < pos:  # truncated or replaced
            pos = 0
        if size > pos:
            with open(path, "rb") as f:
                f.seek(pos)
                chunk = f.read(size - pos)
            pos = size
            yield chunk.decode(errors="replace")
            continue
        if not run.supervised():
            return
        time.sleep(poll)


# -- down --------------------------------------------------------------------------
def stop(run: RunDir, timeout: float | None = None) -> dict[str, Any]:
    """Stop the fleet of ``run``; return what was done and any process that had to be killed by hand."""
    state = run.read_state()
    if state is None:
        raise ControlError(f"{run.path} has no state.json: nothing was started here")
    report: dict[str, Any] = {"supervisor": None, "killed": [], "left": []}
    pid = supervisor_pid(state)
    if timeout is None:
        try:
            grace = run.read_plan().stop_grace_s
        except (OSError, ValueError):
            grace = 5.0
        stages = {p.get("stage", 0) for p in state["processes"]} or {0}
        timeout = grace * (len(stages) + 1) + 5.0
    if pid is not None:
        os.kill(pid, signal.SIGTERM)
        report["supervisor"] = pid
        deadline = time.monotonic() + timeout
        while proctab.is_same(pid, state["supervisor"].get("start_ticks")) and time.monotonic() < deadline:
            time.sleep(0.05)
        if proctab.is_same(pid, state["supervisor"].get("start_ticks")):
            os.kill(pid, signal.SIGKILL)  # its children die with it (PR_SET_PDEATHSIG); the sweep below checks
        state = run.read_state() or state
    report["killed"] = _sweep(state)
    report["left"] = [p["name"] for p in state["processes"] if _members(p)]
    if report["killed"] and not run.supervised():
        for proc in state["processes"]:
            if proc["state"] in LIVE:
                proc["state"] = "stopped"
        state["supervisor"]["state"] = "stopped"
        run.write_state(state)
    return report


def _members(proc: dict[str, Any]) -> list[proctab.ProcInfo]:
    if not proc.get("pid") or proc.get("start_ticks") is None:
        return []
    return proctab.group_members(proc["pid"], proc["start_ticks"])


def _sweep(state: dict[str, Any], grace: float = 3.0) -> list[str]:
    """Stop, by hand, whatever of the fleet outlived its supervisor: SIGTERM, then SIGKILL."""
    stray = [p for p in state["processes"] if _members(p)]
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for proc in stray:
            for member in _members(proc):
                try:
                    os.kill(member.pid, sig)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + (grace if sig == signal.SIGTERM else 2.0)
        while any(_members(p) for p in stray) and time.monotonic() < end:
            time.sleep(0.05)
    return [p["name"] for p in stray]
