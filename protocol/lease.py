"""The task lease: how long a robot and its task's owner station may go without hearing each other.

A partition leaves both sides alive, and each may think the other died. The rule that keeps a task from
being done twice (docs/reliability.md, "Partitions"), in simulated seconds of the world's clock:

- **The robot** holds a task on a lease from the owner station. Any word from the owner renews it: its
  ``StationInfo`` (at least every second) or a ``TaskStatus``, by the message's own stamp. Once the owner
  has been silent for more than ``LEASE_S``, the robot takes no further sub-task step of that task: it
  stops, holds, and reports its progress to the owner every ``HOLD_REPORT_S`` until the owner answers with
  the task's ``TaskStatus``. It resumes when that names it the holder at its round, and drops the task
  otherwise.
- **The station** re-auctions a held task only once it has not heard the holder for ``LEASE_S`` plus
  ``REAUCTION_MARGIN_S`` (a lost liveliness token waits as long): in a full partition the robot has
  stopped by then. The robot's ``RobotInfo`` (every 2 s), bids, acknowledgements and reports count.
- **Rounds**: every report and acknowledgement carries its auction round. The station refuses those of a
  round older than the task's latest one, so a late "done" or accept from before a re-auction can never
  complete or take a re-awarded task; it answers them with the authoritative ``TaskStatus`` instead.
"""

from __future__ import annotations

#: A robot takes no sub-task step once its task's owner has been silent this long (simulated seconds).
LEASE_S = 6.0
#: A station waits this much longer than the lease before it re-auctions a silent holder's task.
REAUCTION_MARGIN_S = 6.0
#: A robot on hold reports its progress to the owner this often, until the owner answers.
HOLD_REPORT_S = 2.0
