"""Action (and condition) nodes of BehaviorTree.CPP 4, one file per family: AlwaysSuccess/AlwaysFailure,
Script/ScriptCondition, SetBlackboard/UnsetBlackboard, Sleep, WasEntryUpdated."""

from .always import AlwaysFailure, AlwaysSuccess
from .blackboard import SetBlackboard, UnsetBlackboard
from .script import ScriptAction, ScriptCondition
from .sleep import Sleep
from .updated import WasEntryUpdated

__all__ = [
    "AlwaysFailure",
    "AlwaysSuccess",
    "ScriptAction",
    "ScriptCondition",
    "SetBlackboard",
    "Sleep",
    "UnsetBlackboard",
    "WasEntryUpdated",
]
