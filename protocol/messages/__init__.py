"""Every message btfleet sends between processes, as msgspec Structs.

``MESSAGES`` lists all top-level messages; the contract test and the JSON
Schema export iterate over it.
"""

from .auction import (
    DEFAULT_PLAN_INFLATION_M,
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    BidKind,
    Evaluation,
    PathLeg,
    TaskLegs,
    TaskTransfer,
    TransferAck,
)
from .bt import BB_MAX_ENTRIES, BbValue, BtBlackboard, BtNode, BtStatus, BtTree, BtTreeRequest, NodeStatus
from .common import SCHEMA_MAJOR, SCHEMA_MINOR, ErrorReply, Message, Point, Pose, Twist
from .robot import (
    INTENT_MAX_POINTS,
    PATH_MAX_POINTS,
    Collisions,
    HelpCall,
    HelpReason,
    PlannedPath,
    RangeScan,
    RegistrationReply,
    RobotInfo,
    RobotIntent,
    RobotRegistration,
    RobotResume,
    RobotState,
    VelocityCommand,
)
from .station import DockAction, DockGrant, DockRequest, DockReservation, HelpList, HelpQuery, HelpRecord, StationInfo
from .task import (
    Drop,
    GoTo,
    Handover,
    Pick,
    SubmitReply,
    SubTask,
    Task,
    TaskHeader,
    TaskList,
    TaskProgress,
    TaskQuery,
    TaskRecord,
    TaskState,
    TaskStatus,
    TaskSubmission,
    Wait,
)
from .world import (
    Clock,
    ClockMode,
    MapInfo,
    MapRequest,
    ObstacleBrief,
    OccupancyGrid,
    RobotBrief,
    StationSite,
    StepDone,
    WorldEvent,
    WorldEventKind,
    WorldMetrics,
    WorldSnapshot,
)

MESSAGES: tuple[type[Message], ...] = (
    Task,
    TaskStatus,
    TaskProgress,
    TaskSubmission,
    SubmitReply,
    TaskQuery,
    TaskList,
    AuctionAnnouncement,
    Bid,
    Award,
    AwardAck,
    TaskTransfer,
    TransferAck,
    HelpCall,
    RobotState,
    VelocityCommand,
    RobotRegistration,
    RegistrationReply,
    RobotInfo,
    Clock,
    StepDone,
    OccupancyGrid,
    MapRequest,
    WorldSnapshot,
    WorldEvent,
    WorldMetrics,
    StationInfo,
    DockRequest,
    DockReservation,
    HelpQuery,
    HelpList,
    BtTree,
    BtStatus,
    BtTreeRequest,
    ErrorReply,
    PlannedPath,
    BtBlackboard,
    RobotIntent,
)

__all__ = [name for name in dir() if not name.startswith("_")]
