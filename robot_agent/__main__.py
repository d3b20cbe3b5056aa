"""The lean robot entry point: ``python -m robot_agent --id r1 ...`` (or ``python robot_agent/__main__.py``).

The same options as ``btfleet robot``, parsed with argparse from the command's own typer signature
(names, defaults, help, ranges, environment variables), then the command function is called as is.
It skips the whole ``btfleet`` CLI (every package's commands, the dashboard's web stack) and typer's
pydantic-based parsing, about 10 MB of resident memory per robot. ``btfleet run`` starts robots this way.
"""

from __future__ import annotations

import sys
from pathlib import Path

if not __package__:  # run as a file: its folder would shadow the standard library (robot_agent/platform.py)
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import argparse
import inspect
import os
import types
import typing


def _base(annotation):
    """``X | None`` -> X; ``list[X]`` -> (list, X)."""
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        return _base(args[0])
    if typing.get_origin(annotation) is list:
        return list, args[0]
    return annotation, None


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


def parser_for(func) -> argparse.ArgumentParser:
    """An argparse parser with the options of a typer command function (``Annotated[..., typer.Option]``)."""
    from typer.models import OptionInfo

    ap = argparse.ArgumentParser(prog="btfleet robot", description=(func.__doc__ or "").strip())
    hints = typing.get_type_hints(func, include_extras=True)
    for name, param in inspect.signature(func).parameters.items():
        annotation, *meta = typing.get_args(hints[name])
        info = next(m for m in meta if isinstance(m, OptionInfo))
        # With Annotated, typer keeps the first flag where a default would go.
        first = [info.default] if isinstance(info.default, str) and info.default.startswith("-") else []
        flags = [*first, *info.param_decls] or [f"--{name.replace('_', '-')}"]
        default = None if param.default is inspect.Parameter.empty else param.default
        if info.envvar and os.environ.get(info.envvar):
            default = os.environ[info.envvar]
        kind, item = _base(annotation)
        kw: dict = {"dest": name, "help": (info.help or "").replace("%", "%%"), "default": default}
        if param.default is inspect.Parameter.empty:
            kw["required"] = True
        if kind is bool:
            ap.add_argument(*flags, action=argparse.BooleanOptionalAction, **kw)
            continue
        if kind is list:
            kw["action"], kind = "append", item
        ap.add_argument(
            *flags, type=_ranged(kind, info.min, info.max, flags[0]) if kind in (int, float) else kind, **kw
        )
    return ap


def main(argv: list[str] | None = None) -> None:
    import typer

    from robot_agent.cli import robot

    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["robot"]:  # ``... __main__.py robot --id r1``: the same argv shape as ``btfleet robot``
        argv = argv[1:]
    args = parser_for(robot).parse_args(argv)
    try:
        robot(**vars(args))
    except typer.Exit as exc:
        sys.exit(exc.exit_code)


if __name__ == "__main__":
    main()
