"""The lean robot entry point: ``python -m robot_agent --id r1 ...`` (or ``python robot_agent/__main__.py``).

The same options as ``btfleet robot``, parsed with argparse from ``robot_options.json``: a copy of that
command's typer signature (names, defaults, help, ranges, environment variables) that
``tests/robot/test_lean_entry.py`` checks against the signature (``python -m robot_agent --write-options``
rewrites it). Then ``robot_agent.entry.run_robot`` runs the robot. It skips the whole ``btfleet`` CLI
(every package's commands, the dashboard's web stack), typer and click: about 12 MB of resident memory
per robot. ``btfleet run`` starts robots this way.
"""

from __future__ import annotations

import sys
from pathlib import Path

if not __package__:  # run as a file: its folder would shadow the standard library (robot_agent/platform.py)
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import argparse
import json
import os
import types
import typing

OPTIONS = Path(__file__).resolve().with_name("robot_options.json")
_KINDS = {"str": str, "int": int, "float": float, "Path": Path}


def _base(annotation):
    """``X | None`` -> X; ``list[X]`` -> (list, X)."""
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        return _base(args[0])
    if typing.get_origin(annotation) is list:
        return list, args[0]
    return annotation, None


def options_of(func) -> list[dict]:
    """The options of a typer command function (``Annotated[..., typer.Option]``), as plain data."""
    import inspect

    from typer.models import OptionInfo

    out = []
    hints = typing.get_type_hints(func, include_extras=True)
    for name, param in inspect.signature(func).parameters.items():
        annotation, *meta = typing.get_args(hints[name])
        info = next(m for m in meta if isinstance(m, OptionInfo))
        # With Annotated, typer keeps the first flag where a default would go.
        first = [info.default] if isinstance(info.default, str) and info.default.startswith("-") else []
        kind, item = _base(annotation)
        default = None if param.default is param.empty else param.default
        out.append({
            "dest": name,
            "flags": [*first, *info.param_decls] or [f"--{name.replace('_', '-')}"],
            "kind": "bool" if kind is bool else "list" if kind is list else kind.__name__,
            "item": item.__name__ if item is not None else None,
            "required": param.default is param.empty,
            "default": str(default) if isinstance(default, Path) else default,
            "help": info.help or "",
            "envvar": info.envvar,
            "min": info.min,
            "max": info.max,
        })  # fmt: skip
    return out


def _ranged(kind, lo, hi, flag):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {kind.__name__}") from None
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            if lo is not None and hi is not None:
                bounds = f"in the range {lo}..{hi}"
            else:
                bounds = f"at least {lo}" if lo is not None else f"at most {hi}"
            raise argparse.ArgumentTypeError(f"{flag} {value} is not {bounds}")
        return value

    return parse


def parser_from(options: list[dict], description: str = "") -> argparse.ArgumentParser:
    """An argparse parser for options as ``options_of`` describes them."""
    ap = argparse.ArgumentParser(prog="btfleet robot", description=description)
    for o in options:
        flags, default = o["flags"], o["default"]
        if o["envvar"] and os.environ.get(o["envvar"]):
            default = os.environ[o["envvar"]]
        kw: dict = {"dest": o["dest"], "help": o["help"].replace("%", "%%"), "default": default}
        if o["required"]:
            kw["required"] = True
        if o["kind"] == "bool":
            ap.add_argument(*flags, action=argparse.BooleanOptionalAction, **kw)
            continue
        kind = _KINDS[o["item"] if o["kind"] == "list" else o["kind"]]
        if o["kind"] == "list":
            kw["action"] = "append"
        if kind is Path and default is not None:
            kw["default"] = Path(default)
        ap.add_argument(
            *flags, type=_ranged(kind, o["min"], o["max"], flags[0]) if kind in (int, float) else kind, **kw
        )
    return ap


def parser_for(func) -> argparse.ArgumentParser:
    """An argparse parser with the options of a typer command function (imports typer)."""
    return parser_from(options_of(func), (func.__doc__ or "").strip())


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["robot"]:  # ``... __main__.py robot --id r1``: the same argv shape as ``btfleet robot``
        argv = argv[1:]
    if argv == ["--write-options"]:
        from robot_agent.cli import robot

        OPTIONS.write_text(json.dumps(options_of(robot), indent=1) + "\n")
        return
    args = parser_from(json.loads(OPTIONS.read_text())).parse_args(argv)

    from robot_agent.entry import run_robot

    run_robot(**vars(args))


if __name__ == "__main__":
    main()
