"""Blackboard scopes, typed ports with {key} references, and the registry for custom leaves."""

from __future__ import annotations

import pytest

from robot_agent.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    Action,
    Blackboard,
    Condition,
    PortError,
    Registry,
    StatefulAction,
    input_port,
    output_port,
)
from robot_agent.bt.builder import load_tree


def test_scopes_remap_autoremap_and_root_keys():
    root = Blackboard()
    root["battery"] = 80
    sub = Blackboard(root, remap={"charge": "battery"})
    assert sub["charge"] == 80
    sub["charge"] = 50
    assert root["battery"] == 50
    sub["local"] = 1
    assert "local" not in root and sub["local"] == 1
    auto = Blackboard(root, autoremap=True)
    auto["seen"] = True
    assert root["seen"] is True
    deeper = Blackboard(sub)
    deeper["@flag"] = "x"
    assert root["flag"] == "x" and deeper["@battery"] == 50
    with pytest.raises(KeyError, match="no key 'nope'"):
        sub.get("nope")


def registry() -> Registry:
    reg = Registry()

    @reg.action("Charge", ports=[input_port("rate", float), input_port("level", int, 10), output_port("done")])
    def charge(node):
        node.set_output("done", node.get_input("rate") * node.get_input("level"))
        return SUCCESS

    @reg.condition("Low", ports=[input_port("battery", int), input_port("limit", int, 20)])
    def low(node):
        return node.get_input("battery") < node.get_input("limit")

    class Drive(StatefulAction):
        ports = (input_port("steps", int),)

        def on_start(self):
            self.left = self.get_input("steps")
            return self.on_running()

        def on_running(self):
            self.left -= 1
            return RUNNING if self.left > 0 else SUCCESS

    reg.action("Drive", Drive)

    class Armed(Condition):
        def check(self):
            return self.blackboard.get("armed", False)

    reg.condition("Armed", Armed)
    return reg


XML = """<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <Sequence>
      <Low battery="{battery}"/>
      <Charge rate="0.5" done="{energy}"/>
      <Action ID="Drive" steps="3"/>
      <Fallback><Armed/><AlwaysSuccess/></Fallback>
    </Sequence>
  </BehaviorTree>
</root>"""


def test_ports_literals_references_defaults_and_outputs():
    tree = load_tree(XML, registry())
    tree.blackboard["battery"] = "12"  # a string on the blackboard converts to the port's type
    assert tree.tick() == RUNNING
    assert tree.blackboard["energy"] == 5.0  # 0.5 (literal, converted) * 10 (default)
    assert tree.tick() == RUNNING and tree.tick() == SUCCESS
    tree.blackboard["battery"] = 90
    assert tree.tick() == FAILURE


def test_wrong_literal_and_unmapped_port_are_errors():
    from robot_agent.bt import TreeFileError

    with pytest.raises(TreeFileError, match=r"<string>:5: port 'rate': 'fast' is not a double"):
        load_tree(XML.replace('rate="0.5"', 'rate="fast"'), registry())
    tree = load_tree(XML, registry())
    with pytest.raises(PortError, match=r"refers to \{battery\}, which is not on the blackboard"):
        tree.tick()


def test_registry_rejects_builtin_ids_and_missing_implementations():
    reg = Registry()
    with pytest.raises(ValueError, match="built-in"):
        reg.action("Sequence", lambda: SUCCESS)
    reg.action("Plain", type("Plain", (Action,), {"tick": lambda self: SUCCESS}))
    assert load_tree('<root><BehaviorTree ID="x"><Plain/></BehaviorTree></root>', reg).tick() == SUCCESS
    from robot_agent.bt import TreeFileError

    text = (
        '<root><BehaviorTree ID="x"><Ghost/></BehaviorTree><TreeNodesModel><Action ID="Ghost"/></TreeNodesModel></root>'
    )
    with pytest.raises(TreeFileError, match="no implementation registered for Action 'Ghost'"):
        load_tree(text, reg)
