"""btfleet's behavior-tree runtime and tools (the seed's section 3.1, BehaviorTree.CPP 4 compatible).

Build trees in Python or load BehaviorTree.CPP v4 XML, register the robot's leaves, tick with the
simulation clock, observe status changes, and render or simulate trees from ``btfleet bt``. Every node
BehaviorTree.CPP 4.10's factory registers is here, with its ports and its semantics (``docs/bt.md``).
"""

from .actions import (
    AlwaysFailure,
    AlwaysSuccess,
    ScriptAction,
    ScriptCondition,
    SetBlackboard,
    Sleep,
    UnsetBlackboard,
    WasEntryUpdated,
)
from .blackboard import Blackboard
from .clock import ManualClock
from .controls import (
    AsyncFallback,
    AsyncSequence,
    Fallback,
    IfThenElse,
    Parallel,
    ParallelAll,
    ReactiveFallback,
    ReactiveSequence,
    Sequence,
    SequenceWithMemory,
    Switch2,
    Switch3,
    Switch4,
    Switch5,
    Switch6,
    TryCatch,
    WhileDoElse,
)
from .decorators import (
    Delay,
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    LoopBool,
    LoopDouble,
    LoopInt,
    LoopString,
    Precondition,
    Repeat,
    RetryUntilSuccessful,
    RunOnce,
    SkipUnlessUpdated,
    SubTree,
    Timeout,
    WaitValueUpdate,
)
from .errors import BTError, PortError, Problem, TickError, TreeFileError
from .leaves import (
    Action,
    Condition,
    Flipper,
    FunctionAction,
    FunctionCondition,
    StatefulAction,
    TwinGroup,
    TwinLeaf,
)
from .node import Node
from .ports import Port, inout_port, input_port, output_port
from .registry import ALIASES, NodeModel, Registry
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status
from .tree import Tree
