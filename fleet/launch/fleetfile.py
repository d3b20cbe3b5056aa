"""Fleet files: a TOML description of named processes, checked and expanded into a ``Plan``.

```toml
name = "demo"                          # fleet namespace; the run directory defaults to ./runs/demo
connect = ["tcp/127.0.0.1:7447"]       # exported to children as BTFLEET_CONNECT; `btfleet ps` asks it
profile = "seed"                       # optional: exported as BTFLEET_PROFILE (docs/profiles.md)

[process.router]
command = "btfleet router --listen tcp/127.0.0.1:7447"
ready = { line = "router ready" }
restart = "on-failure"

[process.robot]                        # one table, several processes: robot@r1, robot@r2
instances = ["r1", "r2"]
command = "btfleet robot --id {instance}"
after = ["router"]
alive = "robot/{instance}"
```

Strings may use ``${VAR}`` and ``${VAR:-default}`` from the environment of ``btfleet up``
(``$$`` is a literal ``$``); ``{instance}``, ``{name}`` and ``{fleet}`` fill in per process.
Relative paths count from the directory ``btfleet up`` runs in. Every error names the file
and the field, and nothing starts.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from fleet.launch.spec import RESTART_POLICIES, Plan, ProcessSpec, Ready, RestartPolicy
from protocol import profiles

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_VAR = re.compile(r"\$(?:\$|\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\})")
_PLACEHOLDERS = ("{instance}", "{name}", "{fleet}")
#: Absurd values are refused: at most this many instances of one table, and durations of at most a day.
MAX_INSTANCES = 1000
DAY_S = 86400.0
NonNegInt = Annotated[int, msgspec.Meta(ge=0, le=1_000_000)]
InstanceCount = Annotated[int, msgspec.Meta(ge=0, le=MAX_INSTANCES)]
Positive = Annotated[float, msgspec.Meta(gt=0, le=DAY_S)]
NonNeg = Annotated[float, msgspec.Meta(ge=0, le=DAY_S)]


class FleetFileError(ValueError):
    """A fleet file that cannot run, with the file and field it is about."""


class _Ready(msgspec.Struct, forbid_unknown_fields=True):
    line: str | None = None
    tcp: str | None = None
    timeout_s: Positive = 15.0


class _Process(msgspec.Struct, forbid_unknown_fields=True):
    command: str | list[str]
    group: str | None = None
    instances: InstanceCount | Annotated[list[str], msgspec.Meta(max_length=MAX_INSTANCES)] | None = None
    env: dict[str, str] = {}
    cwd: str | None = None
    log: str | None = None
    restart: RestartPolicy = "no"
    max_restarts: NonNegInt = 5
    backoff_s: Positive = 0.5
    backoff_max_s: Positive = 30.0
    backoff_reset_s: NonNeg = 10.0
    ready: _Ready | None = None
    after: list[str] = []
    alive: str | None = None


class _Fleet(msgspec.Struct, forbid_unknown_fields=True):
    name: str
    process: dict[str, dict[str, Any]]
    connect: list[str] = []
    #: protocol/profiles.py; None: each process's own default.
    profile: Literal["default", "seed"] | None = None
    run_dir: str | None = None
    stop_grace_s: Positive = 5.0
    env: dict[str, str] = {}


_HINTS = {
    "restart": f"use one of {', '.join(RESTART_POLICIES)}",
    "command": 'a string such as "btfleet router" or a list of arguments',
    "profile": "use default or seed",
}


def _error(source: str, exc: msgspec.ValidationError, prefix: str = "") -> FleetFileError:
    """Turn msgspec's ``... - at `$.a.b``` into ``file: a.b: ...`` with a hint where we have one."""
    text = str(exc)
    reason, _, where = text.partition(" - at `$")
    where = where.rstrip("`").lstrip(".")
    field = ".".join(p for p in (prefix, where) if p)
    missing = re.search(r"missing required field `(\w+)`", reason)
    unknown = re.search(r"unknown field `(\w+)`", reason)
    if missing:
        field = ".".join(p for p in (field, missing.group(1)) if p)
        reason = "is required"
    elif unknown:
        field = ".".join(p for p in (field, unknown.group(1)) if p)
        reason = "is not a known field"
    hint = _HINTS.get(field.rsplit(".", 1)[-1])
    return FleetFileError(f"{source}: {field or '(top level)'}: {reason}{f' ({hint})' if hint else ''}")


def _interpolate(value: Any, env: Mapping[str, str], where: str, source: str) -> Any:
    """Replace ``${VAR}`` / ``${VAR:-default}`` in every string of a parsed TOML value."""
    if isinstance(value, dict):
        return {k: _interpolate(v, env, f"{where}.{k}" if where else k, source) for k, v in value.items()}
    if isinstance(value, list):
        return [_interpolate(v, env, f"{where}[{i}]", source) for i, v in enumerate(value)]
    if not isinstance(value, str):
        return value

    def sub(match: re.Match) -> str:
        if match.group(0) == "$$":
            return "$"
        name, default = match.group(1), match.group(2)
        if name in env and env[name] != "":
            return env[name]
        if default is not None:
            return default
        raise FleetFileError(
            f"{source}: {where}: environment variable {name} is not set (or write ${{{name}:-default}})"
        )

    return _VAR.sub(sub, value)


def _check_env(value: Any, where: str, source: str) -> None:
    """msgspec cannot name a dict key in its errors, so environment tables are checked here."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(item, str):
                kind = type(item).__name__
                raise FleetFileError(
                    f'{source}: {where}.{key}: Expected `str`, got `{kind}` (quote it: {key} = "{item}")'
                )


def _fill(text: str, **values: str) -> str:
    for key in _PLACEHOLDERS:
        text = text.replace(key, values.get(key.strip("{}"), key))
    return text


def default_aliases() -> dict[str, list[str]]:
    """Program names that resolve to this interpreter: ``btfleet`` is the top-level ``cli`` module."""
    return {"btfleet": [sys.executable, "-m", "cli"], "python": [sys.executable], "python3": [sys.executable]}


def _argv(command: str | list[str], aliases: Mapping[str, list[str]], cwd: Path, field: str, source: str):
    try:
        words = shlex.split(command) if isinstance(command, str) else list(command)
    except ValueError as exc:
        raise FleetFileError(f"{source}: {field}: cannot split the command line: {exc}") from exc
    if not words or not words[0]:
        raise FleetFileError(f"{source}: {field}: is empty (give the program to run)")
    program, rest = words[0], words[1:]
    if program in aliases:
        return [*aliases[program], *rest]
    if "/" in program:
        if not (cwd / program).exists():
            raise FleetFileError(f"{source}: {field}: program {program!r} does not exist (relative to {cwd})")
    elif shutil.which(program) is None:
        raise FleetFileError(f"{source}: {field}: program {program!r} is not on PATH")
    return words


def _stages(entries: dict[str, _Process], owners: dict[str, str], source: str) -> dict[str, int]:
    """Each table's stage: 0 without ``after``, else one more than the deepest table it waits for.

    Stages stop in reverse order, the processes of one stage together; a cycle is an error.
    """
    deps: dict[str, set[str]] = {}
    for table, entry in entries.items():
        deps[table] = set()
        for i, ref in enumerate(entry.after):
            if ref in entries:
                deps[table].add(ref)
            elif ref in owners:
                deps[table].add(owners[ref])
            else:
                known = ", ".join(sorted({*entries, *owners}))
                raise FleetFileError(f"{source}: process.{table}.after[{i}]: no process named {ref!r} (known: {known})")
        if table in deps[table]:
            raise FleetFileError(f"{source}: process.{table}.after: a process cannot wait for itself")
    depth: dict[str, int] = {}
    while len(depth) < len(entries):
        ready = [t for t in entries if t not in depth and deps[t] <= set(depth)]
        if not ready:
            stuck = ", ".join(t for t in entries if t not in depth)
            raise FleetFileError(f"{source}: process.*.after: dependency cycle among {stuck}")
        for t in ready:
            depth[t] = 1 + max((depth[d] for d in deps[t]), default=-1)
    return depth


def _check_ready(ready: _Ready | None, field: str, source: str) -> Ready | None:
    if ready is None:
        return None
    if (ready.line is None) == (ready.tcp is None):
        raise FleetFileError(f"{source}: {field}: give exactly one of line or tcp")
    if ready.tcp is not None:
        host, _, port = ready.tcp.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise FleetFileError(f"{source}: {field}.tcp: {ready.tcp!r} is not HOST:PORT")
    return Ready(line=ready.line, tcp=ready.tcp, timeout_s=ready.timeout_s)


def _instances(entry: _Process, table: str) -> list[tuple[str, str]]:
    """(process name, instance) pairs of one table: ``robot@r1`` for instance ``r1``."""
    if entry.instances is None:
        return [(table, "")]
    ids = [str(i) for i in range(1, entry.instances + 1)] if isinstance(entry.instances, int) else entry.instances
    return [(f"{table}@{i}", i) for i in ids]


def parse(
    data: dict[str, Any],
    source: str = "<fleet file>",
    env: Mapping[str, str] | None = None,
    cwd: Path | None = None,
    aliases: Mapping[str, list[str]] | None = None,
    run_dir: str | Path | None = None,
) -> Plan:
    """Check a parsed fleet file and expand it into a ``Plan``; raise ``FleetFileError`` naming the field."""
    env = os.environ if env is None else env
    cwd = (cwd or Path.cwd()).resolve()
    aliases = default_aliases() if aliases is None else aliases
    data = _interpolate(data, env, "", source)
    _check_env(data.get("env"), "env", source)
    for table, raw in (data.get("process") or {}).items() if isinstance(data.get("process"), dict) else ():
        _check_env(raw.get("env") if isinstance(raw, dict) else None, f"process.{table}.env", source)
    try:
        fleet = msgspec.convert(data, _Fleet)
    except msgspec.ValidationError as exc:
        raise _error(source, exc) from None
    if not _NAME.match(fleet.name):
        raise FleetFileError(f"{source}: name: {fleet.name!r} is not a valid fleet name (1-64 letters, digits, _.-)")
    if not fleet.process:
        raise FleetFileError(f"{source}: process: the file defines no process (add a [process.NAME] table)")
    for i, endpoint in enumerate(fleet.connect):
        if "/" not in endpoint:
            raise FleetFileError(f"{source}: connect[{i}]: {endpoint!r} needs a protocol, e.g. tcp/127.0.0.1:7447")

    entries = _entries(fleet, source)
    owners = _owners(entries, source)
    stages = _stages(entries, owners, source)
    base = Path(run_dir) if run_dir is not None else Path(fleet.run_dir or f"runs/{fleet.name}")
    root = base if base.is_absolute() else cwd / base
    fleet_env = {"BTFLEET_FLEET": fleet.name, "PYTHONUNBUFFERED": "1"}
    if fleet.connect:
        fleet_env["BTFLEET_CONNECT"] = ",".join(fleet.connect)
    if fleet.profile is not None:
        fleet_env[profiles.ENV] = fleet.profile
    fleet_env.update(fleet.env)
    specs: list[ProcessSpec] = []
    for table in sorted(entries, key=lambda t: stages[t]):
        after = sorted({n for ref in entries[table].after for n, t in owners.items() if t == ref or n == ref})
        specs += _specs(entries[table], table, fleet.name, stages[table], after, fleet_env, root, cwd, aliases, source)
    return Plan(
        name=fleet.name,
        run_dir=str(root),
        processes=specs,
        connect=list(fleet.connect),
        stop_grace_s=fleet.stop_grace_s,
        source=source,
    )


def _entries(fleet: _Fleet, source: str) -> dict[str, _Process]:
    """Each ``[process.NAME]`` table, checked."""
    entries: dict[str, _Process] = {}
    for table, raw in fleet.process.items():
        if not _NAME.match(table) or "@" in table:
            raise FleetFileError(f"{source}: process.{table}: invalid name (use letters, digits, _ . -)")
        if not isinstance(raw, dict):
            raise FleetFileError(f"{source}: process.{table}: expected a table")
        try:
            entries[table] = msgspec.convert(raw, _Process)
        except msgspec.ValidationError as exc:
            raise _error(source, exc, f"process.{table}") from None
    return entries


def _owners(entries: dict[str, _Process], source: str) -> dict[str, str]:
    """Process name -> its table, every name unique."""
    owners: dict[str, str] = {}
    for table, entry in entries.items():
        if not _instances(entry, table):
            raise FleetFileError(f"{source}: process.{table}.instances: is empty (give ids or a count of at least 1)")
        for name, instance in _instances(entry, table):
            if not _NAME.match(instance or table) or "@" in instance:
                raise FleetFileError(f"{source}: process.{table}.instances: invalid instance {instance!r}")
            if name in owners or (name != table and name in entries):
                raise FleetFileError(f"{source}: process.{table}: duplicate process name {name!r}")
            owners[name] = table
    return owners


def _specs(entry: _Process, table: str, fleet: str, stage: int, after: list[str], fleet_env: dict[str, str],
           root: Path, cwd: Path, aliases: Mapping[str, list[str]], source: str) -> list[ProcessSpec]:  # fmt: skip
    """The processes of one table, placeholders filled in per instance."""
    where = f"process.{table}"
    ready = _check_ready(entry.ready, f"{where}.ready", source)
    specs = []
    for name, instance in _instances(entry, table):
        fill = {"instance": instance, "name": name, "fleet": fleet}
        proc_cwd = Path(_fill(entry.cwd, **fill)) if entry.cwd else cwd
        proc_cwd = proc_cwd if proc_cwd.is_absolute() else cwd / proc_cwd
        if not proc_cwd.is_dir():
            raise FleetFileError(f"{source}: {where}.cwd: {str(proc_cwd)!r} is not a directory")
        command = entry.command
        command = _fill(command, **fill) if isinstance(command, str) else [_fill(w, **fill) for w in command]
        log = Path(_fill(entry.log, **fill)) if entry.log else root / "logs" / f"{name}.log"
        specs.append(
            ProcessSpec(
                name=name,
                argv=_argv(command, aliases, proc_cwd, f"{where}.command", source),
                log=str(log if log.is_absolute() else cwd / log),
                group=entry.group or table,
                env={**fleet_env, **{k: _fill(v, **fill) for k, v in entry.env.items()}},
                cwd=str(proc_cwd),
                restart=entry.restart,
                max_restarts=entry.max_restarts,
                backoff_s=entry.backoff_s,
                backoff_max_s=max(entry.backoff_max_s, entry.backoff_s),
                backoff_reset_s=entry.backoff_reset_s,
                ready=msgspec.structs.replace(ready, line=_fill(ready.line, **fill)) if ready and ready.line else ready,
                after=after,
                alive=_fill(entry.alive, **fill) if entry.alive else None,
                stage=stage,
            )
        )
    return specs


def load(
    path: str | Path,
    env: Mapping[str, str] | None = None,
    cwd: Path | None = None,
    run_dir: str | Path | None = None,
    aliases: Mapping[str, list[str]] | None = None,
) -> Plan:
    """Read, check and expand a fleet file; every problem is a ``FleetFileError`` naming the file and field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise FleetFileError(f"{path}: cannot read the fleet file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise FleetFileError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise FleetFileError(f"{path}: not UTF-8 text: {exc}") from None
    return parse(data, str(path), env=env, cwd=cwd, aliases=aliases, run_dir=run_dir)


def only(plan: Plan, names: list[str]) -> Plan:
    """The plan cut down to ``names`` (process or table names) and what they wait for."""
    if not names:
        return plan
    by_name = {p.name: p for p in plan.processes}
    wanted: set[str] = set()
    for name in names:
        matched = [p.name for p in plan.processes if p.name == name or p.group == name or p.name.split("@")[0] == name]
        if not matched:
            raise FleetFileError(f"{plan.source}: --only {name}: no such process (known: {', '.join(by_name)})")
        wanted.update(matched)
    todo = list(wanted)
    while todo:
        for dep in by_name[todo.pop()].after:
            if dep not in wanted:
                wanted.add(dep)
                todo.append(dep)
    return msgspec.structs.replace(plan, processes=[p for p in plan.processes if p.name in wanted])
