"""The joint close ranks robots within one task exactly as their BIDs do; the seed profile has no joint close.

BIDs come from the packaged CID network (``chain_bid``, the robot's own code), so the counterexample is the
one a real fleet meets: a slow robot near the task's start against a faster one further away.
"""

from __future__ import annotations

from protocol import profiles
from protocol.messages import Bid, BidKind, Pose
from robot_agent.cid.bidding import chain_bid
from robot_agent.cid.inference import packaged
from station.auctioneer import Auctioneer
from station.rounds import AuctionConfig, Changed, SendAward
from tests.station.test_auctioneer import entry, of

TASK_LEG, HOME_LEG = (15.0, 1), (15.0, 1)


def _cid_bid(task: str, robot: str, to_start_m: float, speed: float) -> Bid:
    """``robot``'s BID for ``task`` from ``to_start_m`` away at ``speed``, full battery (three chained legs)."""
    r = chain_bid(packaged("default"), ((to_start_m, 1), TASK_LEG, HOME_LEG), 100.0, speed, "s1")
    return Bid(auction_id=f"{task}/r1", round=1, robot=robot, kind=BidKind.BID, value=r.value,
               evaluations=r.evaluations, pose=Pose(x=0, y=0), battery_pct=100.0, t=0.0)  # fmt: skip


def _close(cfg: AuctionConfig, bids: list[Bid], tasks: int = 2):
    a = Auctioneer("s1", cfg)
    for r in sorted({b.robot for b in bids}):
        a.robot_alive(r)
    for n in range(1, tasks + 1):
        a.submitted(entry(n))
    a.clock(0.0)
    a.take()
    answered = {(b.auction_id, b.robot) for b in bids}
    cannot = [Bid(auction_id=f"{e}/r1", round=1, robot=r, kind=BidKind.CANNOT, value=float("inf"), reason="busy",
                  pose=Pose(x=0, y=0), battery_pct=100.0, t=0.0)
              for e in (f"s1-{n:04d}" for n in range(1, tasks + 1)) for r in sorted({b.robot for b in bids})
              if (f"{e}/r1", r) not in answered]  # fmt: skip
    with a.batch():  # one step's inputs: every robot answered every round, so they close together
        for b in bids + cannot:
            a.bid(b)
    effects = a.take()
    return {s.msg.task_id: s.msg.robot for s in of(effects, SendAward)}, effects


def test_within_one_task_the_joint_close_ranks_by_bid_not_by_reach():
    a = _cid_bid("s1-0001", "rA", 2.0, 0.2)  # 2 m away at 0.2 m/s
    b = _cid_bid("s1-0001", "rB", 10.0, 0.5)  # 10 m away at 0.5 m/s
    # The counterexample of issue 18: A reaches the start first, but B's BID is a quarter of A's.
    assert a.evaluations[0].dT < b.evaluations[0].dT and a.value > 3 * b.value
    other = _cid_bid("s1-0002", "rC", 3.0, 0.4)
    won, effects = _close(AuctionConfig(max_parallel=2), [a, b, other])
    assert won == {"s1-0001": "rB", "s1-0002": "rC"}
    assert any("joint close of 2 rounds" in c.reason for c in of(effects, Changed))


def test_a_robot_wanted_by_two_rounds_goes_where_it_arrives_first_and_the_other_takes_its_next_best_bid():
    # rB is the best BID of both tasks; it reaches s1-0002's start sooner, so s1-0001 takes its next BID (rA).
    bids = [_cid_bid("s1-0001", "rA", 2.0, 0.2), _cid_bid("s1-0001", "rB", 10.0, 0.5),
            _cid_bid("s1-0002", "rB", 4.0, 0.5), _cid_bid("s1-0002", "rA", 30.0, 0.2)]  # fmt: skip
    won, _ = _close(AuctionConfig(max_parallel=2), bids)
    assert won == {"s1-0002": "rB", "s1-0001": "rA"}


def test_the_seed_profile_awards_each_round_on_its_own_by_lowest_bid():
    seed = AuctionConfig(max_parallel=2, **profiles.values("seed", "station"))
    assert seed.joint is False and seed.robot_capacity == 1
    assert AuctionConfig().joint is True and AuctionConfig().robot_capacity == 2  # the default profile

    def plain(task: str, robot: str, value: float) -> Bid:
        return Bid(auction_id=f"{task}/r1", round=1, robot=robot, kind=BidKind.BID, value=value,
                   pose=Pose(x=0, y=0), battery_pct=80, t=0.0)  # fmt: skip

    bids = [plain("s1-0001", "r1", 1.0), plain("s1-0001", "r2", 1.1), plain("s1-0002", "r1", 0.5),
            plain("s1-0002", "r2", 5.0)]  # fmt: skip
    joint, _ = _close(AuctionConfig(max_parallel=2), bids)
    alone, effects = _close(seed, bids)
    assert joint == {"s1-0001": "r2", "s1-0002": "r1"}  # jointly: 1.1 + 0.5
    # each on its own, in priority order: round 1 to its lowest BID (r1), round 2 to the lowest BID left (r2)
    assert alone == {"s1-0001": "r1", "s1-0002": "r2"}
    assert not any("joint close" in c.reason for c in of(effects, Changed))
