"""Robot platforms: what a robot process drives (``base.Platform``), one module per kind of robot."""

from robot_agent.platforms.base import Platform, PlatformError

__all__ = ["Platform", "PlatformError"]
