"""The two-robot motion tests' pieces: a hall split by a wall with a doorway, and an outbox for intents.

Each robot in those tests has its own ``Driver`` and ``IntentSender``; the ``Outbox`` collects what one
publishes so the test can deliver it to the other robot a couple of steps later, as lockstep does.
"""

from __future__ import annotations

from protocol.messages import RobotIntent


def doorway_map(name: str, stations: str = "") -> str:
    """A 12 m x 6 m hall, a wall at x = 6 m with a 1.2 m doorway in its middle (one robot fits through at a
    time), 72-ray scans of 5 m; ``stations`` is the map's ``stations = [...]`` line, if any."""
    return f"""
name = "{name}"
bounds = [0.0, 0.0, 12.0, 6.0]
resolution = 0.1
obstacles = [{{ rect = [5.9, 0.0, 6.1, 2.4] }}, {{ rect = [5.9, 3.6, 6.1, 6.0] }}]
{stations}
[sensors]
rays = 72
range_max = 5.0
"""


class Outbox:
    """Collects what one robot publishes (the test delivers it to the other robot two steps later)."""

    def __init__(self) -> None:
        self.sent: list[RobotIntent] = []

    def publish(self, topic, msg, subject=None) -> None:
        self.sent.append(msg)
