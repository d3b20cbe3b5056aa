"""btfleet's behavior-tree runtime and tools (the seed's section 3.1, BehaviorTree.CPP 4 compatible).

Build trees in Python or load BehaviorTree.CPP v4 XML, register the robot's leaves, tick with the
simulation clock, observe status changes, and render or simulate trees from ``btfleet bt``.
"""

from .blackboard import Blackboard
from .clock import ManualClock
from .controls import Fallback, Parallel, ReactiveFallback, ReactiveSequence, Sequence, SequenceWithMemory
from .decorators import ForceFailure, ForceSuccess, Inverter, Repeat, RetryUntilSuccessful, SubTree, Timeout
from .errors import BTError, PortError, Problem, TickError, TreeFileError
from .leaves import (
    Action,
    AlwaysFailure,
    AlwaysSuccess,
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
from .status import FAILURE, IDLE, RUNNING, SUCCESS, Status
from .tree import Tree
