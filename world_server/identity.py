"""Which robot process owns each robot id: the world refuses a second live process with the same id.

A robot sends ``RobotRegistration.instance``, unique to its process. The same instance registering again is a
retry (or the same robot after a world restart) and gets its body back. Another instance for an id whose owner
is still live is a duplicate and is refused, so two processes never drive one body. Live means the owner's
liveliness token is there, or the world heard from it (a registration or a command) within ``quiet_s`` wall
seconds: a token can reach the world after the registration, and a killed robot's token lingers until its
lease ends. A registration without an instance (an older robot, a test client) is never checked.
"""

from __future__ import annotations

import time
from collections.abc import Callable

#: Wall seconds of silence after which an owner without a liveliness token counts as gone.
QUIET_S = 10.0


class Owners:
    """The instance that registered each robot id, and when the world last heard from it."""

    def __init__(self, alive: Callable[[str], bool], quiet_s: float = QUIET_S, clock=time.monotonic) -> None:
        self._alive, self.quiet_s, self._clock = alive, quiet_s, clock
        self._instance: dict[str, str] = {}
        self._heard: dict[str, float] = {}

    def refusal(self, robot: str, instance: str) -> str | None:
        """Why ``instance`` may not register ``robot`` (another live process holds it), or None."""
        owner = self._instance.get(robot)
        if not instance or not owner or owner == instance:
            return None
        recent = self._clock() - self._heard.get(robot, -1e18) < self.quiet_s
        if not (self._alive(robot) or recent):
            return None
        return (
            f"robot id {robot!r} is taken: another live robot process registered it; give this robot another "
            f"--id, or stop the other one (a stopped robot's id is free {self.quiet_s:g} s after its token is gone)"
        )

    def registered(self, robot: str, instance: str) -> None:
        if instance:
            self._instance[robot] = instance
        self.heard(robot)

    def heard(self, robot: str) -> None:
        self._heard[robot] = self._clock()
