"""btfleet's top floor: what runs, watches and studies a whole fleet.

It sits above the three process packages (``robot_agent``, ``station``, ``world_server``) and may import
them; nothing below imports it. ``launch`` supervises process groups (``btfleet up/ps/logs/down``),
``run`` runs one scenario end to end (``btfleet run``), ``chaos`` injects faults into runs, ``dashboard``
serves the live web view and the BT studio, ``experiments`` reproduces the dissertation's chapter 4, and
``cli`` holds every typer command that the top-level ``cli.py`` wires together.
"""
