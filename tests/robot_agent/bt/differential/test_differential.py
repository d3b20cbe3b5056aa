"""btfleet against BehaviorTree.CPP 4.8 (the ``behaviortreepy`` wheel): random trees of the built-ins both
ship, ticked with the same scripted leaves; every tick's root status and the order of the leaves'
ticks and halts must be identical.

Where 4.8 and 4.10 differ btfleet follows 4.10 (docs/bt.md lists the cases); the generator keeps to
what they share. A tree whose reference ``tickOnce`` spins for ever is given up after a timeout, and
btfleet's own tick still returns (``max_wakeups``).
"""

from __future__ import annotations

import time

from robot_agent.bt import SUCCESS, Registry
from robot_agent.bt.builder import load_tree
from robot_agent.bt.status import FAILURE

from .engines import Reference, compare, ours
from .generate import Case, random_case

#: A ReactiveFallback over a RetryUntilSuccessful over a RunOnce(SequenceWithMemory ...): every pass asks
#: for a wake-up again, so BehaviorTree.CPP's tickOnce never returns.
LIVELOCK_SEED = 4439


def test_a_thousand_random_trees_agree_tick_for_tick():
    t0 = time.monotonic()
    with Reference(timeout=5.0) as reference:
        stats = compare((random_case(seed) for seed in range(1000)), reference)
    elapsed = time.monotonic() - t0
    assert stats["mismatches"] == []
    assert stats["trees"] == 1000 and stats["compared"] >= 995, stats
    assert elapsed < 120, f"{elapsed:.0f} s"


def test_the_smallest_known_mismatch_now_agrees():
    """Parallel(success 1, failure 1) over Repeat(2, C1 succeeds) and C2 fails: FAILURE in BehaviorTree.CPP,
    because Repeat returns RUNNING (and wakes the tree) between its cycles."""
    xml = """<root BTCPP_format="4"><BehaviorTree ID="T"><Parallel success_count="1" failure_count="1">
      <Repeat num_cycles="2"><Leaf name="C1"/></Repeat><Leaf name="C2"/></Parallel></BehaviorTree></root>"""
    case = Case(0, xml, {"C1": ["SUCCESS"], "C2": ["FAILURE"]}, ticks=2)
    mine, _ = ours(case)
    with Reference() as reference:
        kind, theirs = reference.run(case)
    assert kind == "ok" and [s for s, _ in mine] == [s for s, _ in theirs] == ["FAILURE", "FAILURE"]
    reg = Registry()
    reg.action("C1", lambda: SUCCESS)
    reg.action("C2", lambda: FAILURE)
    assert (
        load_tree(xml.replace('<Leaf name="C1"/>', "<C1/>").replace('<Leaf name="C2"/>', "<C2/>"), reg).tick()
        == FAILURE
    )


def test_a_tree_that_spins_in_the_reference_returns_here():
    case = random_case(LIVELOCK_SEED, depth=5, ticks=12)
    t0 = time.monotonic()
    mine, hits = ours(case)
    assert len(mine) == 12 and hits > 0 and time.monotonic() - t0 < 30
    with Reference() as reference:
        assert reference.run(case, timeout=2.0) is None and reference.timeouts == 1
        # the worker was replaced: the next tree runs
        kind, _ = reference.run(random_case(0))
        assert kind == "ok"
