"""Running a random ``Case`` in BehaviorTree.CPP 4.8 (``behaviortreepy``, in a worker process) and in btfleet.

Both record, per ``tickOnce``, the root's status and the leaf events in order (``L3:RUNNING``, ``L3:halt``).
The reference runs in a child process because its ``tickOnce`` can spin for ever (a node that asks for a
wake-up on every pass, such as a ReactiveSequence over a nested Repeat): ``Reference.run`` gives up after
``timeout`` seconds, kills the worker and starts a new one.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Iterator

from robot_agent.bt import BTError, Registry, StatefulAction
from robot_agent.bt.builder import load_tree
from robot_agent.bt.status import NAMES, parse_status

from .generate import Case

Result = list[tuple[str, list[str]]]


class _Script:
    """The leaves' statuses and the events they log, for one case."""

    def __init__(self, case: Case) -> None:
        self.scripts = case.scripts
        self.next = dict.fromkeys(case.scripts, 0)
        self.events: list[str] = []

    def step(self, name: str) -> str:
        statuses = self.scripts[name]
        status = statuses[self.next[name] % len(statuses)]
        self.next[name] += 1
        self.events.append(f"{name}:{status}")
        return status

    def halted(self, name: str) -> None:
        self.events.append(f"{name}:halt")

    def take(self) -> list[str]:
        out, self.events = self.events, []
        return out


# ---- btfleet ------------------------------------------------------------------------------------------
def ours(case: Case) -> tuple[Result, int]:
    """The case ticked by btfleet: per tick (root status, events), and how many ticks hit max_wakeups."""
    script = _Script(case)

    class Leaf(StatefulAction):
        def on_start(self) -> int:
            return parse_status(script.step(self.name))

        def on_running(self) -> int:
            return parse_status(script.step(self.name))

        def on_halted(self) -> None:
            script.halted(self.name)

    reg = Registry()
    reg.register("Leaf", Leaf)
    tree = load_tree(case.xml, reg)
    tree.blackboard.set("x", 0)
    out: Result = []
    for _ in range(case.ticks):
        try:
            status = NAMES[tree.tick()]
        except BTError:  # BehaviorTree.CPP throws there too (an IDLE child, a script that fails)
            out.append(("ERROR", script.take()))
            break
        out.append((status, script.take()))
    return out, tree.wakeup_limit_hits


# ---- BehaviorTree.CPP 4.8 -----------------------------------------------------------------------------
def _reference_worker(conn) -> None:
    import behaviortreepy as bt

    state: dict[str, _Script] = {}
    factory = bt.BehaviorTreeFactory()

    def step(node):
        return getattr(bt.NodeStatus, state["s"].step(node.name()))

    def halted(node) -> None:
        state["s"].halted(node.name())

    factory.register_simple_stateful_action("Leaf", step, step, halted)
    while True:
        case = conn.recv()
        if case is None:
            return
        script = state["s"] = _Script(case)
        try:
            tree = factory.create_tree_from_text(case.xml)
        except Exception as exc:  # the reference refused the tree
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
            continue
        tree.root_blackboard().set_int("x", 0)
        out = []
        for _ in range(case.ticks):
            try:
                status = tree.tick_once().name
            except Exception:
                out.append(("ERROR", script.take()))
                break
            out.append((status, script.take()))
        del tree  # its nodes halt when destroyed: into this case's script, not the next one's
        conn.send(("ok", out))


class Reference:
    """A worker process running behaviortreepy; ``run`` returns None when it timed out."""

    def __init__(self, timeout: float = 5.0) -> None:
        self.timeout = timeout
        self.timeouts = 0
        self._ctx = mp.get_context("fork")
        self._start()

    def _start(self) -> None:
        self._conn, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_reference_worker, args=(child,), daemon=True)
        self._proc.start()
        child.close()

    def run(self, case: Case, timeout: float | None = None) -> tuple[str, object] | None:
        self._conn.send(case)
        if self._conn.poll(self.timeout if timeout is None else timeout):
            try:
                return self._conn.recv()
            except EOFError:  # the worker died: start another
                self._proc.join()
                self._start()
                return ("error", "the reference worker died")
        self.timeouts += 1
        self._proc.kill()
        self._proc.join()
        self._start()
        return None

    def close(self) -> None:
        try:
            self._conn.send(None)
        except OSError:
            pass
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()

    def __enter__(self) -> Reference:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def compare(cases: Iterator[Case], reference: Reference) -> dict:
    """Tick every case in both; returns counts and the first mismatches (seed, tick, ours, theirs)."""
    stats = {"trees": 0, "compared": 0, "ref_timeouts": 0, "ref_errors": 0, "mismatches": []}
    for case in cases:
        stats["trees"] += 1
        mine, hits = ours(case)
        theirs = reference.run(case, timeout=1.0 if hits else None)
        if theirs is None:
            stats["ref_timeouts"] += 1
            continue
        kind, payload = theirs
        if kind == "error":
            stats["ref_errors"] += 1
            stats["mismatches"].append((case.seed, -1, "built", payload))
            continue
        stats["compared"] += 1
        for i, (a, b) in enumerate(zip(mine, payload, strict=False)):
            if a[0] != b[0] or (a[1] != b[1] and a[0] != "ERROR"):
                stats["mismatches"].append((case.seed, i + 1, a, tuple(b)))
                break
        else:
            if len(mine) != len(payload):
                stats["mismatches"].append((case.seed, min(len(mine), len(payload)) + 1, "length", len(payload)))
    return stats
