"""The station process: durable task intake, the auctioneer, charging docks and help handling.

It imports ``protocol`` and never ``robot_agent`` or ``world_server``.
"""
