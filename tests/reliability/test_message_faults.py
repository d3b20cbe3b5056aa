"""The test-only message faults of protocol.loss: seeded drop, delay and reorder on chosen topics."""

from __future__ import annotations

import pytest

from protocol.loss import MessageFaults, message_faults_from_env, parse_faults


def _run(faults: MessageFaults, n: int = 2000) -> list[str]:
    out = []
    for i in range(n):
        topic = "bid" if i % 2 else "cmd_vel"
        out += [p.decode() for _, p in faults(f"btfleet/f/robot/r1/{topic}", f"{topic}{i}".encode())]
    return out


def test_drop_delay_reorder_shares_and_order():
    faults = MessageFaults(drop=0.2, delay=0.1, reorder=0.1, hold=3, topics=("bid",), seed="s")
    sent = _run(faults)
    bids = [m for m in sent if m.startswith("bid")]
    # Other topics pass untouched, in order.
    assert [m for m in sent if m.startswith("cmd_vel")] == [f"cmd_vel{i}" for i in range(0, 2000, 2)]
    assert faults.counts["dropped"] == 1000 - len(bids) - sum(1 for _ in faults._held)
    assert 150 <= faults.counts["dropped"] <= 250 and 60 <= faults.counts["delayed"] <= 140
    assert 60 <= faults.counts["reordered"] <= 140
    assert bids != sorted(bids, key=lambda m: int(m[3:])), "some bids must arrive out of order"
    assert len(set(bids)) == len(bids), "nothing is sent twice"


def test_same_seed_same_faults_and_env_switch():
    a = _run(MessageFaults(drop=0.3, reorder=0.2, seed="x"))
    b = _run(MessageFaults(drop=0.3, reorder=0.2, seed="x"))
    assert a == b != _run(MessageFaults(drop=0.3, reorder=0.2, seed="y"))
    assert message_faults_from_env("robot/r1", {}) is None
    env = {
        "BTFLEET_TEST_FAULTS": "drop=0.4",
        "BTFLEET_TEST_FAULT_TOPICS": "announce,bid",
        "BTFLEET_TEST_FAULT_SEED": "3",
    }
    faults = message_faults_from_env("robot/r1", env)
    assert faults.drop == 0.4 and faults.topics == {"announce", "bid"}


@pytest.mark.parametrize(
    ("spec", "text"),
    [("drop=2", "between 0 and 1"), ("lose=0.1", "use drop=SHARE"), ("drop=x", "is not a number"),
     ("drop=0.6,delay=0.6", "more than 1"), ("hold=0", "not in 1..10000")],
)  # fmt: skip
def test_bad_fault_specs_are_clear_errors(spec, text):
    with pytest.raises(ValueError, match=text):
        MessageFaults(**parse_faults(spec))


def test_a_node_sends_through_its_faults_over_zenoh(make_node):
    from protocol import keys
    from tests.conftest import wait_for

    rx = make_node("client", "rx")
    rx.subscribe(rx.keys.any_speaker(keys.HELP))
    tx = make_node("robot", "r1")
    wait_for(lambda: _send(tx, 1000) or rx.inbox.drain(), timeout=10, what="the route")  # warm the route
    tx.send_faults = MessageFaults(drop=0.5, topics=("help",), seed="z")
    for i in range(200):
        _send(tx, i)
    got: list[int] = []
    kept = 200 - tx.send_faults.counts["dropped"]

    def arrived() -> bool:
        got.extend(e.msg.seq for e in rx.inbox.drain() if e.msg.seq < 1000)  # not the warm-up ones
        return len(got) >= kept

    wait_for(arrived, timeout=10, what="the kept messages")
    assert len(got) == kept and 60 <= len(got) <= 140
    assert got == sorted(got)


def _send(node, seq: int) -> None:
    from protocol import keys
    from protocol.messages import HelpCall, HelpReason, Pose

    node.publish(keys.HELP, HelpCall(robot="r1", pose=Pose(x=0, y=0), reason=HelpReason.OTHER, seq=seq))
