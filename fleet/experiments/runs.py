"""Spawn many `btfleet run` processes (a few at a time) and read back their summaries."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class RunSpec:
    """One `btfleet run`: a grid cell (NR, NT) under one configuration."""

    config: str  # "synthetic", "learned", "paper"
    robots: int
    tasks_per_robot: int
    seed: int
    results: Path
    cid_arch: str = "default"
    cid_from: Path | None = None
    sim_time_limit_s: float = 3600.0
    extra: tuple[str, ...] = field(default_factory=tuple)

    @property
    def label(self) -> str:
        return f"{self.config} NR={self.robots} NT={self.tasks_per_robot}"

    def argv(self) -> list[str]:
        cmd = [sys.executable, "-m", "cli", "run", "--robots", str(self.robots)]
        cmd += ["--tasks-per-robot", str(self.tasks_per_robot), "--seed", str(self.seed), "--lockstep"]
        cmd += ["--cid-arch", self.cid_arch, "--results", str(self.results), "--progress", "plain"]
        cmd += ["--sim-time-limit", str(self.sim_time_limit_s)]
        if self.cid_from is not None:
            cmd += ["--cid-from", str(self.cid_from)]
        return cmd + list(self.extra)


@dataclass
class RunResult:
    spec: RunSpec
    returncode: int
    summary: dict[str, Any] | None
    error: str = ""


def run_one(spec: RunSpec, timeout_s: float = 1800.0) -> RunResult:
    """Run one `btfleet run` to its end; its output goes to ``<results>.out``."""
    spec.results.parent.mkdir(parents=True, exist_ok=True)
    log = spec.results.with_suffix(".out")
    with log.open("w") as out:
        try:
            rc = subprocess.run(spec.argv(), stdout=out, stderr=subprocess.STDOUT, timeout=timeout_s).returncode
        except subprocess.TimeoutExpired:
            return RunResult(spec, 124, _summary(spec.results), f"wall timeout {timeout_s} s")
    summary = _summary(spec.results)
    return RunResult(spec, rc, summary, "" if summary else f"no summary.json (see {log})")


def _summary(results: Path) -> dict[str, Any] | None:
    path = results / "summary.json"
    return json.loads(path.read_text()) if path.is_file() else None


def run_all(
    specs: list[RunSpec], jobs: int, on_done: Callable[[RunResult], None] | None = None, *, reuse: bool = False
) -> list[RunResult]:
    """Run ``specs`` with at most ``jobs`` at once; results in the order of ``specs``.

    ``reuse``: a spec whose results directory already holds a summary is read, not run again (a resumed
    experiment); an unfinished directory is removed and run again.
    """
    results: dict[int, RunResult] = {}
    todo = []
    for i, s in enumerate(specs):
        summary = _summary(s.results) if reuse else None
        if summary is not None:
            done = summary["tasks"]["completed"] == summary["tasks"]["total"]
            results[i] = RunResult(s, 0 if done else 1, summary)
            if on_done:
                on_done(results[i])
            continue
        if reuse and s.results.exists():
            shutil.rmtree(s.results)
        todo.append(i)
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(run_one, specs[i]): i for i in todo}
        for fut in as_completed(futures):
            res = fut.result()
            results[futures[fut]] = res
            if on_done:
                on_done(res)
    return [results[i] for i in range(len(specs))]
