"""BehaviorTree.CPP v4 XML: our own file with includes and SubTree remapping, round trips, errors with lines."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robot_agent.bt import FAILURE, SUCCESS, Registry, TreeFileError
from robot_agent.bt.builder import build, load_tree, stub_leaves
from robot_agent.bt.xml_io import Document, NodeSpec, TreeDef, check, dumps, load, loads

DATA = Path(__file__).parent / "data"


def mission_registry(log: list[str]) -> Registry:
    reg = Registry()

    def set_goal(node):
        node.set_output("output", node.get_input("value"))
        return SUCCESS

    def move(node):
        node.set_output("arrived", f"{node.get_input('goal')}@{node.get_input('speed')}")
        return SUCCESS

    def store(node):
        node.set_output("to", node.get_input("from"))
        return SUCCESS

    def write(node):
        log.append(node.get_input("message"))
        return SUCCESS

    reg.action("SetGoal", set_goal)
    reg.action("Move", move)
    reg.action("Store", store)
    reg.action("Log", write)
    reg.action("Check", lambda node: SUCCESS if node.get_input("expect") == "dock-3@0.8" else FAILURE)
    return reg


def test_own_file_with_includes_subtree_remapping_and_both_syntaxes_loads_and_ticks():
    log: list[str] = []
    tree = load_tree(DATA / "mission.xml", mission_registry(log))
    assert tree.tick() == SUCCESS
    bb = tree.blackboard
    assert bb["target"] == "dock-3"
    assert bb["arrival"] == "dock-3@0.8"  # Move read goal via {target} and speed "0.8" as a float
    assert "arrived" not in bb and "goal" not in bb  # the subtree's own keys stay in its scope
    assert log == ["dock-3@0.8", "flipped"]  # the _autoremap subtree read {arrival}; one twin ran
    assert tree.tick() == SUCCESS
    assert log[2:] == ["dock-3@0.8", "flipped", "flipped"]  # Flipper now failed, so both twins ran
    types = [n.type_id for n in tree.nodes]
    assert types.count("SubTree") == 2 and "Fallback" in types and "Inverter" in types and "ForceSuccess" in types


def test_save_writes_cpp_names_models_and_twins_and_reloads_the_same():
    doc = load(DATA / "mission.xml")
    text = dumps(doc)
    assert "<Selector" not in text and "<Invert>" not in text and "<Success>" not in text
    assert '<Fallback name="seed names">' in text and "<Inverter>" in text and "<ForceSuccess>" in text
    assert '<Condition ID="Flipper"/>' in text  # not shipped by BehaviorTree.CPP: declared for it
    assert 'ID="Sequence"' not in text  # built-ins are not redeclared
    assert text.count('_twin="log"') == 2 and '<SubTree ID="GoTo">' in text
    again = loads(text)
    assert again.trees == doc.trees and again.main == "Mission"
    assert dumps(again) == text


def test_robot_tree_is_valid_on_its_own_and_round_trips():
    from robot_agent import trees

    doc = load(trees.path("robot"))
    assert check(doc) == []
    tree = build(doc, leaf_factory=stub_leaves)
    assert [n.name for n in tree.nodes if n.type_id == "CallHelp"] == ["CallHelp"] * 3
    assert len(tree.twin_groups) == 1 and len(tree.twin_groups[0].members) == 3
    assert loads(dumps(doc)).trees == doc.trees


# ---- errors with file and line ---------------------------------------------------------------------------
def problems_of(text: str) -> list[str]:
    doc = loads(text, file="t.xml", strict=False)
    return [str(p) for p in check(doc)]


def test_malformed_xml_names_the_line():
    with pytest.raises(TreeFileError) as err:
        loads('<root BTCPP_format="4">\n  <BehaviorTree ID="A">\n    <Sequence>\n  </BehaviorTree>\n</root>', "bad.xml")
    assert str(err.value).startswith("bad.xml:4: malformed XML: mismatched tag")


BAD = """<root BTCPP_format="4" main_tree_to_execute="A">
  <BehaviorTree ID="A">
    <Sequence>
      <Frobnicate/>
      <Inverter>
        <AlwaysSuccess/>
        <AlwaysFailure/>
      </Inverter>
      <Repeat/>
      <SubTree ID="Nowhere"/>
      <Timeout msec="soon"><AlwaysSuccess/></Timeout>
      <AlwaysSuccess colour="red"/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def test_every_error_is_listed_with_its_line():
    problems = problems_of(BAD)
    assert "t.xml:4: unknown node ID 'Frobnicate': register it or declare it in <TreeNodesModel>" in problems
    assert "t.xml:5: decorator 'Inverter' must have exactly one child, it has 2" in problems
    assert "t.xml:9: decorator 'Repeat' must have exactly one child, it has 0" in problems
    assert "t.xml:9: missing mandatory port 'num_cycles' of 'Repeat'" in problems
    assert "t.xml:10: missing subtree 'Nowhere': no <BehaviorTree ID='Nowhere'>" in problems
    assert any(p.startswith("t.xml:11: port 'msec': 'soon' is not a int") for p in problems)
    assert any(p.startswith("t.xml:12: 'AlwaysSuccess' has no port 'colour'") for p in problems)
    assert len(problems) == 7
    with pytest.raises(TreeFileError) as err:
        build(loads(BAD, "t.xml", strict=False))
    assert len(err.value.problems) == 7


def test_subtree_model_mandatory_port_and_twin_mismatch():
    text = """<root BTCPP_format="4" main_tree_to_execute="M">
  <BehaviorTree ID="M">
    <Sequence>
      <SubTree ID="S"/>
      <AlwaysSuccess _twin="g"/>
      <AlwaysFailure _twin="g"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="S"><AlwaysSuccess/></BehaviorTree>
  <TreeNodesModel><SubTree ID="S"><input_port name="goal"/></SubTree></TreeNodesModel>
</root>"""
    problems = problems_of(text)
    assert "t.xml:4: missing mandatory port 'goal' of SubTree 'S'" in problems
    assert any(p.startswith("t.xml:6: twin group 'g' mixes 'AlwaysSuccess'") for p in problems)


def test_include_cycle_names_the_include_line(tmp_path):
    (tmp_path / "a.xml").write_text(
        '<root BTCPP_format="4">\n  <include path="b.xml"/>\n'
        '  <BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>\n</root>'
    )
    (tmp_path / "b.xml").write_text('<root BTCPP_format="4">\n\n  <include path="a.xml"/>\n</root>')
    with pytest.raises(TreeFileError) as err:
        load(tmp_path / "a.xml")
    assert str(err.value) == f"{tmp_path / 'b.xml'}:3: include cycle: a.xml -> b.xml -> a.xml"


def test_missing_include_and_subtree_cycle(tmp_path):
    text = """<root BTCPP_format="4" main_tree_to_execute="A">
  <include path="gone.xml"/>
  <BehaviorTree ID="A"><SubTree ID="B"/></BehaviorTree>
  <BehaviorTree ID="B"><SubTree ID="A"/></BehaviorTree>
</root>"""
    doc = loads(text, "t.xml", base_dir=tmp_path, strict=False)
    problems = [str(p) for p in check(doc)]
    assert problems[0].startswith("t.xml:2: cannot read")
    assert "t.xml:4: subtree cycle: A -> B -> A" in problems


# ---- round trip over random trees ------------------------------------------------------------------------
CONTROLS = ["Sequence", "ReactiveSequence", "SequenceWithMemory", "Fallback", "ReactiveFallback", "Parallel"]
DECORATORS = {"Inverter": {}, "ForceSuccess": {}, "ForceFailure": {}, "Repeat": {"num_cycles": "2"}}
LEAVES = ["AlwaysSuccess", "AlwaysFailure", "Flipper", "Go", "Ok"]
names = st.none() | st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=8)


def leaf_spec(draw_id: str, name, twin) -> NodeSpec:
    ports = {"goal": "{target}"} if draw_id == "Go" else {}
    return NodeSpec(draw_id, name=name, ports=ports, twin=twin if draw_id == "Ok" else None)


leaves = st.builds(leaf_spec, st.sampled_from(LEAVES), names, st.none() | st.just("pair"))
subtree_refs = st.builds(lambda n: NodeSpec("Sub", name=n, subtree=True, ports={"x": "{y}"}), names)


def extend(children):
    controls = st.builds(
        lambda i, n, kids: NodeSpec(i, name=n, children=kids),
        st.sampled_from(CONTROLS),
        names,
        st.lists(children, min_size=1, max_size=4),
    )
    decorators = st.builds(
        lambda i, n, kid: NodeSpec(i, name=n, ports=dict(DECORATORS[i]), children=[kid]),
        st.sampled_from(list(DECORATORS)),
        names,
        children,
    )
    return controls | decorators


random_trees = st.recursive(leaves | subtree_refs, extend, max_leaves=20)


def document(root: NodeSpec) -> Document:
    from robot_agent.bt.ports import Port
    from robot_agent.bt.registry import NodeModel

    doc = Document(main="Main")
    doc.trees["Main"] = TreeDef("Main", root)
    doc.trees["Sub"] = TreeDef("Sub", NodeSpec("Ok"))
    doc.models["Go"] = NodeModel("Go", "Action", (Port("goal", type=str, cpp_type="std::string"),))
    doc.models["Ok"] = NodeModel("Ok", "Condition")
    return doc


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_trees)
def test_load_save_load_gives_the_same_tree(root):
    doc = document(root)
    text = dumps(doc)
    again = loads(text)
    assert again.trees == doc.trees
    assert dumps(again) == text
    assert check(again) == []
    tree = build(again, leaf_factory=stub_leaves)  # and it runs
    assert tree.tick() in (1, 2, 3)
