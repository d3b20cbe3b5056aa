"""Fallback family, the seed's Selector (Algorithm 1: succeed or run as soon as a child does, fail when all fail).

``Fallback`` resumes a RUNNING child (BehaviorTree.CPP); ``ReactiveFallback`` starts from the first child
on every tick, the seed's Selector ticked from the root each time, and a RUNNING child halts the others;
``AsyncFallback`` returns RUNNING (waking the tree) between two children. The tick loops are ``Chain``'s,
shared with the Sequence family.
"""

from __future__ import annotations

from ..status import FAILURE, SUCCESS
from ._common import Chain


class Fallback(Chain):
    type_id = "Fallback"
    passing, deciding = FAILURE, SUCCESS


class ReactiveFallback(Fallback):
    type_id = "ReactiveFallback"
    reactive = True


class AsyncFallback(Fallback):
    type_id = "AsyncFallback"
    interruptible = True
