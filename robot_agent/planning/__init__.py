"""Path planning on the static map: inflated occupancy grid, exact 8-connected search, smoothing.

The robot calls :class:`Planner` for every path it needs: to drive, and for the CID inputs
``np`` (number of path segments) and ``d`` (path length, m) of bids and continue/return checks.
"""

from .grid import GridMap
from .planner import Plan, Planner, StationPlan
from .rosmap import load_ros_map

__all__ = ["GridMap", "Plan", "Planner", "StationPlan", "load_ros_map"]
