"""Sequence family (the seed's Algorithm 2: fail or run as soon as a child does, succeed when all do).

* ``Sequence`` (BehaviorTree.CPP): a RUNNING child is resumed on the next tick without re-ticking the
  children before it; a failure restarts from the first child.
* ``ReactiveSequence``: every tick starts again from the first child, exactly the seed's Algorithm 2 ticked
  from the root each time; a child left RUNNING by an earlier tick is halted when an earlier child stops it.
* ``SequenceWithMemory``: like Sequence, but a failure does not restart: the failed child is ticked again.

The tick loop is ``Chain``'s, shared with the Fallback family.
"""

from __future__ import annotations

from ..status import FAILURE, SUCCESS
from ._common import Chain


class Sequence(Chain):
    type_id = "Sequence"
    passing, deciding = SUCCESS, FAILURE


class SequenceWithMemory(Sequence):
    type_id = "SequenceWithMemory"
    # BehaviorTree.CPP keeps the index on failure and on halt: completed children stay completed
    keep_index = True


class ReactiveSequence(Sequence):
    type_id = "ReactiveSequence"
    reactive = True
