"""Process groups without Docker: a generic supervisor and the ``btfleet up/ps/logs/down`` commands.

It spawns command lines and never imports a robot, a station or the world.
``Supervisor`` (poll-driven, reusable by ``btfleet run``) starts ``ProcessSpec``s in
dependency order, restarts them with exponential back-off and stops them in
reverse order; ``fleetfile`` turns a TOML fleet file into specs; ``daemon``,
``rundir`` and ``control`` make a supervised fleet reachable from any terminal.
"""

from fleet.launch.fleetfile import FleetFileError, load, parse
from fleet.launch.spec import Plan, ProcessSpec, Ready
from fleet.launch.supervisor import Supervisor

__all__ = ["FleetFileError", "Plan", "ProcessSpec", "Ready", "Supervisor", "load", "parse"]
