"""Sequence family (the seed's Algorithm 2: fail or run as soon as a child does, succeed when all do).

* ``Sequence`` (BehaviorTree.CPP): a RUNNING child is resumed on the next tick without re-ticking the
  children before it; a failure resets every child and restarts from the first.
* ``ReactiveSequence``: every tick starts again from the first child, exactly the seed's Algorithm 2 ticked
  from the root each time; a RUNNING child halts the others.
* ``SequenceWithMemory`` (``SequenceStar`` in version 3): a failure does not restart: the failed child is
  ticked again, finished children are not redone, not even after a halt. Interruptible, as in
  BehaviorTree.CPP: it returns RUNNING between two children.
* ``AsyncSequence``: a Sequence that returns RUNNING (waking the tree) between two children.

The tick loops are ``Chain``'s, shared with the Fallback family.
"""

from __future__ import annotations

from ..status import FAILURE, SUCCESS
from ._common import Chain


class Sequence(Chain):
    type_id = "Sequence"
    passing, deciding = SUCCESS, FAILURE


class SequenceWithMemory(Sequence):
    type_id = "SequenceWithMemory"
    keep_index = True
    interruptible = True


class ReactiveSequence(Sequence):
    type_id = "ReactiveSequence"
    reactive = True


class AsyncSequence(Sequence):
    type_id = "AsyncSequence"
    interruptible = True
