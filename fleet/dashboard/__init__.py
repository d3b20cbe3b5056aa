"""The live web dashboard of a fleet (``btfleet dashboard``): it listens to the fleet's Zenoh keys and
shows the map, robots, tasks, help calls and every robot's behavior tree in the browser.

The BT studio's server side lives in ``studio`` and is mounted by ``server``. The web stack (starlette,
uvicorn, websockets) is the optional ``btfleet[dashboard]`` extra.
"""
