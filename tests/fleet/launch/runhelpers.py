"""Helpers for the ``btfleet run`` tests: run it as a real OS process and find what it started."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from fleet.launch import proctab
from tests.conftest import REPO, btfleet_cmd

ENV = {"PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}


def maps_dir() -> Path:
    here = REPO.parent / "shared" / "maps"
    return here if here.is_dir() else Path("/work/shared/maps")


def run_btfleet(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        btfleet_cmd("run", "--progress", "plain", *args),
        cwd=cwd,
        env={**os.environ, **ENV},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def start_btfleet(*args: str, cwd: Path, log: Path) -> subprocess.Popen:
    """``btfleet run`` in its own session (as from a terminal), output to ``log``."""
    out = open(log, "w")  # noqa: SIM115 - the child keeps writing to it after we return
    return subprocess.Popen(
        btfleet_cmd("run", "--progress", "plain", *args),
        cwd=cwd,
        env={**os.environ, **ENV},
        stdout=out,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _living(matches) -> list[int]:
    """Living (not zombie) processes whose /proc entry ``matches``; one that vanishes meanwhile is passed over."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            hit = matches(entry)
        except OSError:
            continue
        info = proctab.info(int(entry.name))
        if hit and info is not None and info.state != "Z":
            found.append(int(entry.name))
    return found


def processes_mentioning(text: str) -> list[int]:
    """Living processes whose command line contains ``text`` (the run's results directory)."""
    return _living(lambda entry: text in (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"))


def children_of_run(runner_pid: int) -> list[int]:
    """Living processes started for the run of ``runner_pid``: their environment names its fleet ``run<pid>``."""
    marker = f"BTFLEET_FLEET=run{runner_pid}".encode()
    return _living(
        lambda entry: int(entry.name) != runner_pid and marker in (entry / "environ").read_bytes().split(b"\0")
    )


def events(results: Path) -> list[dict]:
    return [json.loads(line) for line in (results / "events.jsonl").read_text().splitlines()]


def summary(results: Path) -> dict:
    return json.loads((results / "summary.json").read_text())
