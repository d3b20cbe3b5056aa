"""The world process: a pymunk 2D world with maps, robots, battery physics, sensors and the clock.

It imports ``protocol`` and never ``robot_agent`` or ``station``.
"""
