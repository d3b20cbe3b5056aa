"""Control nodes of BehaviorTree.CPP 4, one file per family: the Sequence and Fallback families (one tick
loop, ``_common``), Parallel and ParallelAll, IfThenElse and WhileDoElse, Switch2-6, TryCatch."""

from .conditional import IfThenElse, WhileDoElse
from .fallback import AsyncFallback, Fallback, ReactiveFallback
from .parallel import Parallel, ParallelAll
from .sequence import AsyncSequence, ReactiveSequence, Sequence, SequenceWithMemory
from .switch import Switch2, Switch3, Switch4, Switch5, Switch6
from .try_catch import TryCatch

__all__ = [
    "AsyncFallback",
    "AsyncSequence",
    "Fallback",
    "IfThenElse",
    "Parallel",
    "ParallelAll",
    "ReactiveFallback",
    "ReactiveSequence",
    "Sequence",
    "SequenceWithMemory",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "TryCatch",
    "WhileDoElse",
]
