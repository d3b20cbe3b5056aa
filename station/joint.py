"""The joint close: which robot wins which of the rounds that close in the same step.

The pairs (round, robot) of every finite, valid bid are taken best first, one award per robot and per
round. What orders them is the predicted minutes until the robot reaches the task's start (the rest of
its current task, then the first leg of its BID), when every bid carries its legs: a task's own legs are
the same whoever does it, so they should not decide between tasks, and within one task this ranks robots
as their BIDs do. Without legs it is the BID. Ties go to the higher-priority round, then the lower robot id.
"""

from __future__ import annotations

from collections.abc import Callable

from .rounds import Round


def _reach_key(closing: list[Round]) -> Callable[[Round, str, float], float]:
    bids = [rnd.bids[robot] for rnd in closing for _v, robot in rnd.ranking]
    if not bids or not all(b.evaluations for b in bids):
        return lambda rnd, robot, value: value
    return lambda rnd, robot, value: rnd.bids[robot].dT_before_min + rnd.bids[robot].evaluations[0].dT


def winners(closing: list[Round], eligible: Callable[[Round, str], bool]) -> dict[str, str]:
    """task id -> the robot it goes to, for the ``closing`` rounds (ranked, in priority order)."""
    order = {rnd.task_id: i for i, rnd in enumerate(closing)}
    reach = _reach_key(closing)
    pairs = sorted((reach(rnd, robot, v), v, order[rnd.task_id], robot, rnd) for rnd in closing
                   for v, robot in rnd.ranking)  # fmt: skip
    taken: set[str] = set()
    won: dict[str, str] = {}
    for _k, _v, _i, robot, rnd in pairs:
        if rnd.task_id in won or robot in taken or not eligible(rnd, robot):
            continue
        won[rnd.task_id] = robot
        taken.add(robot)
    return won
