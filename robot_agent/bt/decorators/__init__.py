"""Decorators of BehaviorTree.CPP 4, one file per family: the seed's three and KeepRunningUntilFailure
(``basic``), Repeat and RetryUntilSuccessful (``repeat``), Timeout and Delay (``timing``), RunOnce and
Precondition (``once``), the Loop nodes, SkipUnlessUpdated and WaitValueUpdate (``updated``), SubTree."""

from .basic import ForceFailure, ForceSuccess, Inverter, KeepRunningUntilFailure
from .loop import LoopBool, LoopDouble, LoopInt, LoopString
from .once import Precondition, RunOnce
from .repeat import Repeat, RetryUntilSuccessful
from .subtree import SubTree
from .timing import Delay, Timeout
from .updated import SkipUnlessUpdated, WaitValueUpdate

__all__ = [
    "Delay",
    "ForceFailure",
    "ForceSuccess",
    "Inverter",
    "KeepRunningUntilFailure",
    "LoopBool",
    "LoopDouble",
    "LoopInt",
    "LoopString",
    "Precondition",
    "Repeat",
    "RetryUntilSuccessful",
    "RunOnce",
    "SkipUnlessUpdated",
    "SubTree",
    "Timeout",
    "WaitValueUpdate",
]
