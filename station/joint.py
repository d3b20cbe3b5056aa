"""The joint close: which robot wins which of the rounds that close in the same step.

Within one task robots rank exactly as their BIDs do: each round's candidate is its lowest finite, valid
BID among the robots no round of this batch took yet (ties to the lower robot id). Across tasks, the
candidate that would reach its task's start soonest is awarded first (the predicted minutes of the rest
of its current task, then the first leg of its BID), when every bid carries its legs; a task's own legs
are the same whoever does it, so they should not decide which task is served first. Without legs it is
the BID. Ties go to the lower BID, then the higher-priority round, then the lower robot id. Then every
round left draws its candidate again from the robots left, and so on: one award per robot and per round.

The cost of ranking by BID within a task: the robot that would arrive first can lose a task to one that
arrives later but finishes it with a lower dB x dT (a faster or better-charged robot further away).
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
    taken: set[str] = set()
    won: dict[str, str] = {}
    while True:
        best = None
        for rnd in closing:
            if rnd.task_id in won:
                continue
            # the round's candidate: its best BID among the robots left (ranking is sorted by BID, robot)
            cand = next(((v, r) for v, r in rnd.ranking if r not in taken and eligible(rnd, r)), None)
            if cand is None:
                continue
            key = (reach(rnd, cand[1], cand[0]), cand[0], order[rnd.task_id], cand[1])
            if best is None or key < best[0]:
                best = (key, rnd.task_id, cand[1])
        if best is None:
            return won
        won[best[1]] = best[2]
        taken.add(best[2])
