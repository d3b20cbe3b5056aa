"""Task submission for ``btfleet run``: every task of the layout through its station's SUBMIT queryable,
with its release time, before the first simulated step."""

from __future__ import annotations

import time
from collections.abc import Callable

from fleet.run import generate
from fleet.run.observer import Observer
from fleet.run.scenario import Scenario, ScenarioError
from protocol import keys
from protocol.messages import ErrorReply, SubmitReply, TaskSubmission
from protocol.transport import Node

#: Wall seconds a station has to accept a task (it refuses them until the world's map answered).
ACCEPT_TIMEOUT_S = 30.0


class SubmitError(RuntimeError):
    """A station that did not accept a task in time."""


def submission(sc: Scenario, task: generate.TaskPlan) -> TaskSubmission:
    return TaskSubmission(
        start=generate.point(task.start),
        goal=generate.point(task.goal),
        requirements=task.requirements,
        priority=task.priority,
        body=task.subtasks,
        release_time=task.release_s,
        client_ref=f"{sc.name}-{sc.seed}-{task.index}",
    )


def submit_all(node: Node, sc: Scenario, lay: generate.Layout, obs: Observer, poll: Callable[[], None]) -> list[str]:
    """Submit every task in order; the station-given task ids, each also expected by ``obs``."""
    ids = []
    for task in lay.tasks:
        reply = submit_one(node, sc, task, submission(sc, task), poll)
        ids.append(reply.task_id)
        obs.expect_task(
            reply.task_id,
            reply.station or task.station,
            {
                "index": task.index,
                "start": list(task.start),
                "goal": list(task.goal),
                "requirements": task.requirements,
                "release_s": task.release_s,
            },
        )
    return ids


def submit_one(
    node: Node, sc: Scenario, task: generate.TaskPlan, sub: TaskSubmission, poll: Callable[[], None]
) -> SubmitReply:
    """Ask until the station accepts; a refusal other than "no map yet" is the scenario's error."""
    deadline = time.monotonic() + ACCEPT_TIMEOUT_S
    last = "no answer"
    while time.monotonic() < deadline:
        poll()
        for answer in node.query(keys.SUBMIT, task.station, sub, timeout=2.0, role="station"):
            if isinstance(answer, SubmitReply) and answer.ok:
                return answer
            if isinstance(answer, SubmitReply) and "map has not answered" not in answer.error:
                raise ScenarioError(
                    f"{sc.source or 'scenario'}: task[{task.index}]"
                    f"{'.' + answer.field if answer.field else ''}: station {task.station} refused it: "
                    f"{answer.error}"
                )
            last = answer.error if isinstance(answer, (SubmitReply, ErrorReply)) else repr(answer)
        time.sleep(0.1)
    raise SubmitError(f"station {task.station} did not accept task[{task.index}] within {ACCEPT_TIMEOUT_S:g} s: {last}")
