"""Fleet files for the launcher tests, written from Python values rather than copied TOML text."""

from __future__ import annotations

import json


def toml_value(value) -> str:
    """``value`` (a string, number, bool, list or dict of them) as a TOML value (a dict as an inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(map(toml_value, value)) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML value for {value!r}")


def fleet_toml(name: str, processes: dict[str, dict], env: dict[str, str] | None = None, **settings) -> str:
    """A fleet file named ``name``: top-level ``settings``, an ``[env]`` table, one ``[process.N]`` table each."""
    lines = [f"name = {toml_value(name)}", *(f"{k} = {toml_value(v)}" for k, v in settings.items())]
    if env:
        lines += ["[env]", *(f"{k} = {toml_value(v)}" for k, v in env.items())]
    for process, fields in processes.items():
        lines += [f"[process.{process}]", *(f"{k} = {toml_value(v)}" for k, v in fields.items())]
    return "\n".join(lines) + "\n"


def ready(line: str, timeout_s: float = 30) -> dict:
    """A process's ``ready`` check: ``line`` in its output within ``timeout_s``."""
    return {"line": line, "timeout_s": timeout_s}


def helper(module: str, *args: str, **fields) -> dict:
    """A process running one of the helper scripts of ``tests/fleet/launch/procs`` with ``args``."""
    return {"command": " ".join([f"python -m tests.fleet.launch.procs.{module}", *args]), **fields}


#: A process whose child (a grandchild of the supervisor) says ``forker <pid>`` once it runs.
FORKER = helper("forker", ready=ready("grandchild"))
