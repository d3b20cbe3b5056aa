"""The robot process's command line: ``python -m robot_agent --id r1 ...``, which is also ``btfleet robot``.

The options are ``robot_agent.options``; the work is ``robot_agent.entry.run_robot``. ``btfleet run`` and
fleet files start robots this way, so a robot process never loads the rest of the ``btfleet`` CLI.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> None:
    from robot_agent.options import parse

    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["robot"]:  # ``python -m robot_agent robot --id r1``: the argv shape of ``btfleet robot``
        argv = argv[1:]
    args = parse(argv)

    from robot_agent.entry import run_robot

    run_robot(**vars(args))


if __name__ == "__main__":
    main()
