"""The robot process: its behavior tree, planner, Context Information Database and bidder.

It imports ``protocol`` and never ``station`` or ``world_server``.
"""
