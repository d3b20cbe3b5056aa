"""The live web dashboard of a fleet (``btfleet dashboard``): it listens to the fleet's Zenoh keys and
shows the map, robots, tasks, help calls and every robot's behavior tree in the browser.

It imports only ``protocol`` (and starlette/uvicorn); the BT studio's server side lives with the BT
tools in ``robot_agent.bt.studio`` and is mounted by the top-level ``cli.py``.
"""
