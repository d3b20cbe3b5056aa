"""Composite (control-flow) nodes: Sequence and Fallback families, and Parallel."""

from .fallback import Fallback, ReactiveFallback
from .parallel import Parallel
from .sequence import ReactiveSequence, Sequence, SequenceWithMemory

__all__ = ["Fallback", "Parallel", "ReactiveFallback", "ReactiveSequence", "Sequence", "SequenceWithMemory"]
