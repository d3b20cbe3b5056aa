"""What the ported BehaviorTree.CPP gtest cases need: its test nodes, written for btfleet, and a factory.

BehaviorTree.CPP's tests use ``ConditionTestNode`` and ``SyncActionTest`` (return a settable status and
count their ticks), ``AsyncActionTest`` (a threaded action that finishes after a time; here the time is
the tree's ``ManualClock``, moved by the test) and ``RegisterTestTick`` (``TestA``, ``TestB``, ...: count
and succeed). Every one keeps its status, so a test can read ``node.status`` as the gtest reads
``node.status()``. Each test module cites the gtest file and test name it ports; the code is ours.
"""

from __future__ import annotations

from robot_agent.bt import IDLE, RUNNING, SKIPPED, SUCCESS, Action, Condition, ManualClock, Registry
from robot_agent.bt.builder import build
from robot_agent.bt.status import FAILURE
from robot_agent.bt.xml_io import loads

S, F, R, I, K = SUCCESS, FAILURE, RUNNING, IDLE, SKIPPED  # noqa: E741 (I for IDLE, as the gtests read)


class _SettableTest:
    """A node that returns its settable ``result`` and counts its ticks (keeps its status)."""

    keeps_status = True

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self.result = SUCCESS
        self.tick_count = 0

    def tick(self) -> int:
        self.tick_count += 1
        self.status = self.result
        return self.result


class ConditionTest(_SettableTest, Condition):
    """BehaviorTree.CPP's ConditionTestNode."""


class SyncActionTest(_SettableTest, Action):
    """BehaviorTree.CPP's SyncActionTest."""


class AsyncActionTest(Action):
    """BehaviorTree.CPP's AsyncActionTest: RUNNING at its first tick, done after ``ms`` of the tree's clock."""

    keeps_status = True
    default_ms = 100
    default_result = SUCCESS

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self.result = self.default_result
        self.ms = self.default_ms
        self.tick_count = self.success_count = self.failure_count = 0
        self.halted = 0
        self._t0 = 0.0

    def tick(self) -> int:
        now = self.tree.clock()
        if self.status == IDLE:
            self.status = RUNNING
            self.tick_count += 1
            self._t0 = now
            return RUNNING
        if self.status == RUNNING and (now - self._t0) * 1000.0 >= self.ms - 1e-9:
            self.status = self.result
            self.success_count += self.result == SUCCESS
            self.failure_count += self.result == FAILURE
        return self.status

    def halt(self) -> None:
        if self.status == RUNNING:
            self.halted += 1
        self.status = IDLE


class Factory:
    """A registry with the test nodes, a manual clock, and ``TestA``... counters (``test_tick``)."""

    def __init__(self) -> None:
        self.registry = Registry()
        self.clock = ManualClock()
        self.counters: list[int] = []
        self.registry.register("ConditionTest", ConditionTest)
        self.registry.register("SyncActionTest", SyncActionTest)
        self.registry.register("AsyncActionTest", AsyncActionTest)

    def test_tick(self, prefix: str = "Test", n: int = 6) -> list[int]:
        """``RegisterTestTick``: ``TestA``... succeed and count their ticks in ``self.counters``."""
        self.counters = [0] * n
        for i in range(n):

            def tick(i=i) -> int:
                self.counters[i] += 1
                return SUCCESS

            self.registry.action(f"{prefix}{chr(ord('A') + i)}", tick)
        return self.counters

    def tree(self, xml: str, **options):
        """A tree from ``xml`` (``BTCPP_format`` and ``<root>`` added when missing)."""
        if "<root" not in xml:
            xml = f'<root BTCPP_format="4"><BehaviorTree ID="MainTree">{xml}</BehaviorTree></root>'
        return build(loads(xml), self.registry, clock=self.clock, **options)

    def fixture(self, xml: str):
        """Nodes assembled by hand, as a gtest fixture does: no wake-up signal; tick with ``execute_root``."""
        return self.tree(xml, wake_up=False)

    def advance(self, ms: float) -> None:
        self.clock.advance(ms / 1000.0)


def node(tree, name: str):
    """The one node named ``name``."""
    found = [n for n in tree.nodes if n.name == name]
    assert len(found) == 1, f"{len(found)} nodes named {name!r}"
    return found[0]


def statuses(tree, *names: str) -> list[int]:
    return [node(tree, n).status for n in names]


def tick_while_running(tree, factory: Factory, step_ms: float = 10, limit: int = 10_000) -> int:
    """BehaviorTree.CPP's ``tickWhileRunning``: tick until not RUNNING, ``step_ms`` of clock between ticks."""
    s = tree.tick()
    for _ in range(limit):
        if s != RUNNING:
            return s
        factory.advance(step_ms)
        s = tree.tick()
    raise AssertionError("still RUNNING")


class Stats:
    """Per node name, how often it changed to SUCCESS and FAILURE (BehaviorTree.CPP's TreeObserver)."""

    def __init__(self, tree) -> None:
        self.success: dict[str, int] = {}
        self.failure: dict[str, int] = {}
        tree.add_observer(self)

    def __call__(self, tree, changes) -> None:
        for node_id, status in changes:
            name = tree.nodes[node_id].name
            if status == SUCCESS:
                self.success[name] = self.success.get(name, 0) + 1
            elif status == FAILURE:
                self.failure[name] = self.failure.get(name, 0) + 1


def timed(ms: float, result: int = SUCCESS) -> type[AsyncActionTest]:
    """An AsyncActionTest class that takes ``ms`` and returns ``result`` (BehaviorTree.CPP's TestNode)."""
    return type("TimedTest", (AsyncActionTest,), {"default_ms": ms, "default_result": result})
