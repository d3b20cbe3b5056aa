"""``--profile seed``: every robot knob takes chapter 3's value, explicit options win, and the knobs act.

The network and the synthetic rows are checked on the shipped weights and the generator; queue depth 0
through the robot's own ``Commitment`` and ``Bidder``, with a real Zenoh node hearing what it sends.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from protocol import keys, profiles
from protocol.messages import AuctionAnnouncement, Bid, BidKind, Pose
from robot_agent.bidder import Bidder
from robot_agent.cid import synthetic
from robot_agent.cid.features import accuracy
from robot_agent.cid.inference import packaged
from robot_agent.cid.store import CIDStore
from robot_agent.cid.trainer import load_model
from robot_agent.commitment import Commitment
from robot_agent.config import RobotConfig
from robot_agent.context import Assignment
from robot_agent.options import parse
from robot_agent.planning import GridMap, Planner
from robot_agent.robot_cid import RobotCID
from tests.conftest import REPO, wait_for
from tests.robot_agent.test_skills import Heard, _facts, _task

SEED = {"queue_depth": 0, "cid_arch": "paper", "synthetic_battery": "formula", "check_period": 0.0,
        "check_speed": "current", "continue_latch": False, "bid_gate": False, "award_hold": 0.0}  # fmt: skip


def _knobs(args) -> dict:
    return {k: getattr(args, k) for k in SEED}


def test_the_seed_profile_sets_every_robot_knob_and_explicit_options_win():
    assert _knobs(parse(["--id", "r1", "--profile", "seed"], {})) == SEED
    assert _knobs(parse(["--id", "r1"], {"BTFLEET_PROFILE": "seed"})) == SEED
    d = RobotConfig(fleet="f", id="r1")
    default = {"queue_depth": d.queue_depth, "cid_arch": d.cid_arch, "synthetic_battery": d.synthetic_battery,
               "check_period": d.check_period_s, "check_speed": d.check_speed, "continue_latch": d.continue_latch,
               "bid_gate": d.bid_gate, "award_hold": d.award_hold_s}  # fmt: skip
    assert _knobs(parse(["--id", "r1"], {})) == default
    assert default == {**SEED, **{k: profiles.default(kn) for kn, k in (
        ("queue_depth", "queue_depth"), ("cid_arch", "cid_arch"), ("synthetic_battery", "synthetic_battery"),
        ("check_period_s", "check_period"), ("check_speed", "check_speed"), ("continue_latch", "continue_latch"),
        ("bid_gate", "bid_gate"), ("award_hold_s", "award_hold"))}}  # fmt: skip
    mixed = parse(["--id", "r1", "--profile", "seed", "--queue-depth=1", "--cid-arch", "default", "--continue-latch",
                   "--check-per", "5"], {})  # fmt: skip
    assert _knobs(mixed) == {**SEED, "queue_depth": 1, "cid_arch": "default", "continue_latch": True,
                             "check_period": 5.0}  # fmt: skip


def test_a_bad_profile_exits_2_with_one_line():
    out = subprocess.run([sys.executable, "-m", "robot_agent", "--id", "r1", "--profile", "paper"],
                         capture_output=True, text=True, timeout=60, cwd=REPO)  # fmt: skip
    assert out.returncode == 2 and "profile 'paper': use default or seed" in out.stderr
    assert "Traceback" not in out.stderr


def test_the_seed_network_is_the_4_20_20_2_linear_one_trained_on_the_formula_as_written():
    rows = synthetic.generate(2000, seed=3, rule="formula")
    assert np.allclose(rows.y[:, 1], rows.y[:, 0] * 0.05)  # dB = dT x 0.05, B in %
    assert np.allclose(synthetic.generate(2000, seed=3).y[:, 1], rows.y[:, 0] * 5)  # the default: 5 % per minute
    with pytest.raises(ValueError, match="unknown battery rule"):
        synthetic.generate(10, rule="percent")
    seed = packaged("paper", "formula")
    assert seed.layout == "4-20-20-2" and seed.activation == "linear" and seed.transform == "raw"
    assert load_model(CIDStore(":memory:"), "paper", "formula").to_bytes() == seed.to_bytes()
    # It learned the formula's scale: on a 141 m path at 0.1 m/s (23.6 min) it predicts about 1.2 %, not 118 %.
    d_t, d_b = seed.predict(141.0, 1, 80.0, 0.1)
    assert 0 < d_b < 3.0 and d_t > 10
    words = packaged("paper")
    assert words.predict(141.0, 1, 80.0, 0.1)[1] > 30
    # The default network trained on the formula (the synthetic-battery ablation) fits it like its twin.
    assert accuracy(packaged("default", "formula").predict_batch(rows.x), rows.y) >= 0.96


@pytest.mark.parametrize(("profile", "kind"), [("seed", BidKind.CANNOT), ("default", BidKind.BID)])
def test_a_committed_robot_sends_no_bid_with_the_seed_queue_depth(make_node, profile, kind):
    r1, station = make_node("robot", "r1"), make_node("station", "s1")
    station.subscribe(station.keys.any_speaker(keys.BID, subject="s1"))
    heard = Heard(station)
    heard.linked(r1, keys.BID, Bid(auction_id="hello/r1", round=1, robot="r1", kind=BidKind.CANNOT,
                                   value=math.inf, pose=Pose(x=0, y=0), battery_pct=80.0), subject="s1")  # fmt: skip
    facts = _facts(r1, x=2.0, y=5.0, battery=80.0)
    task = _task("s1-0001", (4.0, 5.0), (8.0, 5.0))
    facts.assignment = Assignment(auction_id="s1-0001/r1", round=1, auctioneer="s1", auctioneer_role="station",
                                  owner="s1", task=task, accepted_at=10.0)  # fmt: skip
    planner = Planner(GridMap(np.zeros((100, 300), dtype=bool), 0.1), robot_radius=0.2, margin=0.05,
                      stations={"s1": (1.0, 5.0)})  # fmt: skip
    knobs = profiles.values(profile, "robot")
    cid = RobotCID(planner, arch=knobs["cid_arch"], synthetic=knobs["synthetic_battery"])
    bidder = Bidder(facts, cid, r1, speed=lambda: None, route_leg=lambda: ([facts.position(), (8.0, 5.0)], None),
                    keep_alive=lambda: None, hold_s=knobs["award_hold_s"])  # fmt: skip
    commitment = Commitment(facts, knobs["queue_depth"], None, None, None, changed=lambda: None)
    try:
        nxt = _task("s1-0002", (12.0, 5.0), (20.0, 5.0)).header
        bidder.on_announce(AuctionAnnouncement(auction_id="s1-0002/r1", round=1, auctioneer="s1", task=nxt,
                                               deadline=30.0, t=10.0), "station")  # fmt: skip
        bidder.flush(commitment.busy_reason(), queue_open=commitment.queue_open(transferring=False))
        (bid,) = wait_for(lambda: heard.of(Bid), what="r1's answer")
        assert bid.auction_id == "s1-0002/r1" and bid.kind == kind
        if kind == BidKind.CANNOT:  # the explicit answer of design note 6, no BID
            assert bid.reason == "committed to s1-0001" and bid.value == math.inf
        else:  # queue depth 1: a BID chained after the current task
            assert math.isfinite(bid.value) and bid.dT_before_min > 0
    finally:
        cid.close()
