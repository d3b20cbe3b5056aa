"""Tasks from a file: ``btfleet station --tasks FILE.toml`` submits them once, at start.

Each ``[[task]]`` table takes ``start = [x, y]``, ``goal = [x, y]`` and optionally
``requires = ["lift"]`` (``requirements``, the old name, still loads), ``priority``,
``subtasks = "goto:1,2;pick;goto:5,5;drop"`` and ``release_time``. Task *i* of file F carries the client reference
``file:F:i``, so a restarted station does not accept it twice.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import msgspec

from protocol.messages import Point, TaskSubmission
from protocol.messages.common import not_finite, validation_reason

from .intake import IntakeError, parse_capabilities, parse_subtasks

KNOWN = {"start", "goal", "requires", "requirements", "priority", "subtasks", "release_time"}


class ScenarioError(ValueError):
    """A task file that cannot be read, naming the file, the task and the problem."""


def _point(value, where: str) -> Point:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, int | float) for v in value)):
        raise ScenarioError(f"{where}: expected [x, y] in metres, got {value!r}")
    bad = next((float(v) for v in value if not math.isfinite(v)), None)
    if bad is not None:
        raise ScenarioError(f"{where}: {not_finite(bad)} is not a coordinate")
    return Point(x=float(value[0]), y=float(value[1]))


def load_tasks(path: Path) -> list[TaskSubmission]:
    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"cannot read task file {path}: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"task file {path} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    tables = data.get("task", [])
    if not isinstance(tables, list):
        raise ScenarioError(f"{path}: 'task' must be an array of tables ([[task]])")
    out = []
    for i, t in enumerate(tables):
        where = f"{path} task {i}"
        unknown = set(t) - KNOWN
        if unknown:
            raise ScenarioError(f"{where}: unknown key(s) {sorted(unknown)} (known: {sorted(KNOWN)})")
        if "start" not in t or "goal" not in t:
            raise ScenarioError(f"{where}: needs start and goal")
        if "requires" in t and "requirements" in t:
            raise ScenarioError(f"{where}: give requires or requirements (its old name), not both")
        try:
            sub = TaskSubmission(
                start=_point(t["start"], f"{where} start"),
                goal=_point(t["goal"], f"{where} goal"),
                requirements=parse_capabilities(list(t.get("requires", t.get("requirements", [])))),
                priority=int(t.get("priority", 0)),
                body=parse_subtasks(t["subtasks"]) if t.get("subtasks") else [],
                release_time=float(t.get("release_time", 0.0)),
                client_ref=f"file:{Path(path).name}:{i}",
            )
            out.append(msgspec.msgpack.decode(msgspec.msgpack.encode(sub), type=TaskSubmission))
        except msgspec.ValidationError as exc:
            raise ScenarioError(f"{where}: {validation_reason(exc, sub)}") from None
        except (IntakeError, TypeError, ValueError) as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    return out
