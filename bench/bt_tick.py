"""Tick cost of btfleet's BT runtime against py_trees, measured in one process.

Trees: a flat Sequence of 100 always-SUCCESS leaves, and the robot's tree (robot_agent/trees/robot.xml)
with stub leaves (an uncommitted robot: every block runs, ReturnAndRecharge and NegotiateTask succeed).
Cost per node = time per tick / nodes the tick reached (the same nodes in both libraries).
The last line is JSON for the flat tree: {"btfleet_us_per_node": X, "py_trees_us_per_node": Y, "ratio": Y/X}.
``--smoke`` runs the same measurements with a hundredth of the ticks (seconds, for ``make test``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import py_trees

from robot_agent import trees
from robot_agent.bt import SUCCESS, Action, Registry
from robot_agent.bt.builder import load_tree
from robot_agent.bt.observers import ChangeRecorder

N_LEAVES = 100


def best_per_tick(tick, ticks: int, repeats: int = 7) -> float:
    """Best seconds per tick over ``repeats`` runs of ``ticks`` ticks."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(ticks):
            tick()
        best = min(best, (time.perf_counter() - t0) / ticks)
    return best


def ok() -> int:
    return SUCCESS


class OkAction(Action):
    def tick(self) -> int:
        return SUCCESS


def flat_btfleet(leaf: str = "Ok"):
    reg = Registry()
    reg.action("Ok", ok)
    reg.action("OkClass", OkAction)
    body = "".join(f"<{leaf}/>" for _ in range(N_LEAVES))
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="Flat"><Sequence>{body}</Sequence></BehaviorTree></root>'
    return load_tree(xml, reg)


def flat_py_trees():
    root = py_trees.composites.Sequence("Flat", memory=False)
    root.add_children([py_trees.behaviours.Success(f"s{i}") for i in range(N_LEAVES)])
    root.setup_with_descendants()
    return root


# ---- the robot's tree --------------------------------------------------------------------------------------
ROBOT_LEAVES = {
    "IsCommitted": False,
    "IsNotCommitted": True,
    "CanContinue": True,
    "CanReturn": True,
    "CommitmentChanged": False,
    "Perception": SUCCESS,
    "CallHelp": SUCCESS,
    "TransferTask": SUCCESS,
    "ReturnAndRecharge": SUCCESS,
    "NegotiateTask": SUCCESS,
    "ExecuteTask": SUCCESS,
    "NotifyFinish": SUCCESS,
}


def robot_btfleet():
    reg = Registry()
    for name, value in ROBOT_LEAVES.items():
        if isinstance(value, bool):
            reg.condition(name, lambda v=value: v)
        else:
            reg.action(name, lambda v=value: v)
    return load_tree(trees.path("robot"), reg)


class _PyLeaf(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, value) -> None:
        super().__init__(name)
        ok_status = py_trees.common.Status.SUCCESS
        self.result = ok_status if value is True or value == SUCCESS else py_trees.common.Status.FAILURE

    def update(self):
        return self.result


def robot_py_trees():
    """The same tree in py_trees: memoryless Sequence/Selector are the seed's (reactive) nodes."""
    seq = lambda name, *kids: _with(py_trees.composites.Sequence(name, memory=False), kids)  # noqa: E731
    sel = lambda name, *kids: _with(py_trees.composites.Selector(name, memory=False), kids)  # noqa: E731
    leaf = lambda name: _PyLeaf(name, ROBOT_LEAVES[name])  # noqa: E731
    root = seq(
        "Root",
        sel("Emergency", leaf("Perception"), leaf("CallHelp")),
        sel(
            "Keep-alive",
            seq(
                "Committed",
                leaf("IsCommitted"),
                sel("Transfer task", leaf("CanContinue"), leaf("TransferTask"), leaf("CallHelp")),
            ),
            seq(
                "Not committed",
                leaf("IsNotCommitted"),
                sel(
                    "Return and recharge", seq("Return", leaf("CanReturn"), leaf("ReturnAndRecharge")), leaf("CallHelp")
                ),
            ),
        ),
        sel(
            "Task selection",
            seq("Get a task", leaf("IsNotCommitted"), leaf("NegotiateTask")),
            seq("Execute", leaf("ExecuteTask"), leaf("NotifyFinish")),
            leaf("CommitmentChanged"),
        ),
    )
    root.setup_with_descendants()
    return root


def _with(composite, kids):
    composite.add_children(list(kids))
    return composite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--smoke", action="store_true", help="a hundredth of the ticks: a quick check that it runs")
    args = parser.parse_args()
    scale = 0.01 if args.smoke else 1.0

    def n(ticks: int) -> int:
        return max(5, int(ticks * scale))

    flat = flat_btfleet()
    flat.tick()
    nodes_flat = len(flat.reached())
    flat_cls = flat_btfleet("OkClass")
    flat_py = flat_py_trees()
    flat_py.tick_once()
    assert flat.tick() == SUCCESS and flat_py.status == py_trees.common.Status.SUCCESS

    bt_us = best_per_tick(flat.tick, n(3000)) / nodes_flat * 1e6
    bt_cls_us = best_per_tick(flat_cls.tick, n(3000)) / nodes_flat * 1e6
    py_us = best_per_tick(flat_py.tick_once, n(100), repeats=5) / nodes_flat * 1e6
    observed = flat_btfleet()
    observed.add_observer(ChangeRecorder())
    obs_us = best_per_tick(observed.tick, n(500)) / nodes_flat * 1e6

    robot = robot_btfleet()
    robot.tick()
    nodes_robot = len(robot.reached())
    robot_py = robot_py_trees()
    robot_py.tick_once()
    assert robot.status == SUCCESS and robot_py.status == py_trees.common.Status.SUCCESS
    r_bt = best_per_tick(robot.tick, n(20000)) / nodes_robot * 1e6
    r_py = best_per_tick(robot_py.tick_once, n(1000), repeats=5) / nodes_robot * 1e6

    from importlib.metadata import version

    print(f"py_trees {version('py_trees')}, Python {sys.version.split()[0]}")
    print(f"flat Sequence of {N_LEAVES} leaves ({nodes_flat} nodes per tick), us per node per tick:")
    print(f"  btfleet, function leaves      {bt_us:8.4f}")
    print(f"  btfleet, Action-class leaves  {bt_cls_us:8.4f}")
    print(f"  btfleet, with an observer     {obs_us:8.4f}")
    print(f"  py_trees                      {py_us:8.4f}   ratio {py_us / bt_us:6.1f}x")
    print(f"robot tree, stub leaves ({nodes_robot} nodes reached per tick), us per node per tick:")
    print(f"  btfleet                       {r_bt:8.4f}   ({1e6 / (r_bt * nodes_robot):,.0f} ticks/s)")
    print(f"  py_trees                      {r_py:8.4f}   ratio {r_py / r_bt:6.1f}x")
    print(
        json.dumps(
            {
                "btfleet_us_per_node": round(bt_us, 4),
                "py_trees_us_per_node": round(py_us, 4),
                "ratio": round(py_us / bt_us, 1),
            }
        )
    )


if __name__ == "__main__":
    main()
