"""Decorators: one child, a function applied to its status."""

from .basic import ForceFailure, ForceSuccess, Inverter
from .repeat import Repeat, RetryUntilSuccessful
from .subtree import SubTree
from .timeout import Timeout

__all__ = ["ForceFailure", "ForceSuccess", "Inverter", "Repeat", "RetryUntilSuccessful", "SubTree", "Timeout"]
