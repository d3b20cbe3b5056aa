"""The robot's skills, one of each: what the tree's leaves and the inbox ask.

Each skill gets only the narrow interface it needs (``robot_agent.context``) and returns its decisions
(``robot_agent.decisions``); this bundle is how the agent hands them to the leaves and the dispatcher.
"""

from __future__ import annotations

from dataclasses import dataclass

from .bidder import Bidder
from .executor import Executor
from .help import HelpSignal
from .recharge import Recharger
from .transfer import Transfer


@dataclass(frozen=True)
class Skills:
    bidder: Bidder
    executor: Executor
    transfer: Transfer
    recharger: Recharger
    help: HelpSignal
