"""Ported from BehaviorTree.CPP 4.10 ``tests/script_parser_test.cpp`` (each test names its gtest).

Not ported: ParserTest.NotInitializedComparison (it needs an entry created with a C++ type and no value,
which a Python blackboard does not have).
"""

from __future__ import annotations

import enum

import pytest

from robot_agent.bt import Blackboard, StatefulAction, input_port, output_port
from robot_agent.bt.scripting import Environment, ScriptError, ScriptSyntaxError, parse_script, validate_script

from .helpers import F, Factory, S, tick_while_running


class Color(enum.IntEnum):
    RED = 1
    BLUE = 3
    GREEN = 5


def run(env: Environment, text: str):
    return parse_script(text)(env)


def fails(env: Environment, text: str) -> bool:
    try:
        run(env, text)
    except (ScriptError, ScriptSyntaxError):
        return True
    return False


def test_any_types():
    """script_parser_test.cpp ParserTest.AnyTypes"""
    env = Environment(Blackboard())
    cases = {"628": 628, "-628": -628, "0x100": 256, "0X100": 256, "3.14": 3.14, "-3.14": -3.14,
             "3.14e2": 314, "3.14e-2": 0.0314, "3e2": 300, "3e-2": 0.03, "'hello world '": "hello world ",
             "true": 1, "false": 0}  # fmt: skip
    for text, expected in cases.items():
        assert run(env, text) == expected, text


def test_any_types_failing():
    """script_parser_test.cpp ParserTest.AnyTypes_Failing"""
    for text in ("0X100g", "0X100.", "3foo", "65.", "65.43foo"):
        assert validate_script(text) is not None, text
    assert validate_script("foo") is None and fails(Environment(Blackboard()), "foo")


def test_equations():
    """script_parser_test.cpp ParserTest.Equations"""
    env = Environment(Blackboard())
    bb = env.blackboard
    assert run(env, "x:= 3; y:=5; x+y") == 8.0 and len(bb.local_items()) == 2
    assert (bb.get("x"), bb.get("y")) == (3, 5)
    for text, result in (("x+=1", 4), ("x += 1", 5), ("x-=1", 4), ("x -= 1", 3), ("x*=2", 6)):
        assert run(env, text) == result and bb.get("x") == result
    assert run(env, "-x") == -6.0
    assert run(env, "x/=2") == 3.0 and bb.get("x") == 3
    expected = {"y": 5, "y/2": 2.5, "y*2": 10, "y-x": 2, "y & x": 5 & 3, "y | x": 5 | 3, "y ^ x": 5 ^ 3}
    for text, result in expected.items():
        assert run(env, text) == result, text
    assert fails(env, "y ^ 5.1")
    assert run(env, "A:='hello'; B:=' '; C:='world'; A+B+C") == "hello world" and len(bb.local_items()) == 5
    run(env, "A= '   right'; B= ' center '; C= 'left    '  ")
    assert [bb.get(k) for k in "ABC"] == ["   right", " center ", "left    "]
    for text in ("x=A", "x='msg'", "A=1.0", " 'hello' = 'world' ", " 'hello' = 2.0 ", " 3.0 = 2.0 "):
        assert fails(env, text), text
    size = len(bb.local_items())
    assert fails(env, "new_var=69") and len(bb.local_items()) == size
    truths = {"x < y": 1, "y > x": 1, "y != x": 1, "y == x": 0, " 'hello' == 'hello'": 1, " 'hello' != 'world'": 1,
              " 'hello' < 'world'": 1, " 'hello' > 'world'": 0, "x > y": 0, "y < x": 0, "y == 5": 1, "x == 3": 1,
              " true ": 1, "(y == x) && (x == 3)": 0, "(y == x) || (x == 3)": 1, " y == x  &&  x == 3 ": 0,
              " y == x  ||  x == 3 ": 1}  # fmt: skip
    for text, result in truths.items():
        assert run(env, text) == result, text
    assert run(env, "y == x ? 'T' : 'F'") == "F" and run(env, "y != x ? 'T' : 'F'") == "T"
    assert run(env, " 'true' ") == "true"
    run(env, "v1:= true; v2:= false")
    assert (bb.get("v1"), bb.get("v2")) == (1, 0)
    assert run(env, " v2 = true ") == 1 and run(env, " v2 = !false ") == 1 and run(env, " v2 = !v2 ") == 0
    assert run(env, "v1 && v2") == 0 and run(env, "v1 || v2") == 1
    assert run(env, " par1:='3'; par2:=3; par1==par2") == 1
    assert run(env, " par1:='3'; par2:=4; par1!=par2") == 1


def test_enums_basic():
    """script_parser_test.cpp ParserTest.EnumsBasic"""
    env = Environment(Blackboard(), {c.name: int(c) for c in Color})
    run(env, "A:=RED"), run(env, "B:=RED"), run(env, "C:=BLUE")
    assert run(env, "A==B") == 1 and run(env, "A!=C") == 1
    assert [Color(int(run(env, k))) for k in "ABC"] == [Color.RED, Color.RED, Color.BLUE]


def test_enums_xml():
    """script_parser_test.cpp ParserTest.EnumsXML"""
    f = Factory()
    f.registry.register_enum("THE_ANSWER", 42)
    f.registry.register_enums(Color)
    tree = f.tree('<Script code="A:=THE_ANSWER; color1:=RED; color2:=BLUE; color3:=GREEN"/>')
    assert tick_while_running(tree, f) == S
    assert [tree.blackboard.get(k) for k in ("A", "color1", "color2", "color3")] == [42, 1, 3, 5]


def test_enums_issue_523():
    """script_parser_test.cpp ParserTest.Enums_Issue_523"""
    f = Factory()
    f.registry.register_enum("BATT", 1)
    f.registry.register_enum("CONTROLLER", 2)
    said = []

    def check_level(node) -> bool:
        if node.get_input("deviceType") == 1:
            node.set_output("isLowBattery", node.get_input("percentage") < 25)
        return True

    f.registry.condition("CheckLevel", check_level, ports=[input_port("percentage", float),
                         input_port("deviceType", int), output_port("isLowBattery", bool)])  # fmt: skip
    f.registry.action("SaySomething", lambda node: said.append(node.get_input("message")) or S,
                      ports=[input_port("message", str)])  # fmt: skip
    tree = f.tree("""<ReactiveSequence>
        <Script code=" deviceA:=BATT; deviceB:=CONTROLLER; battery_level:=30 "/>
        <CheckLevel deviceType="{deviceA}" percentage="{battery_level}" isLowBattery="{isLowBattery}"/>
        <SaySomething message="FIRST low batteries!" _skipIf="!isLowBattery"/>
        <Script code=" battery_level:=20 "/>
        <CheckLevel deviceType="{deviceA}" percentage="{battery_level}" isLowBattery="{isLowBattery}"/>
        <SaySomething message="SECOND low batteries!" _skipIf="!isLowBattery"/></ReactiveSequence>""")
    assert tick_while_running(tree, f) == S
    assert (tree.blackboard.get("deviceA"), tree.blackboard.get("deviceB")) == (1, 2)
    assert tree.blackboard.get("isLowBattery") is True and said == ["SECOND low batteries!"]


def test_issue_595():
    """script_parser_test.cpp ParserTest.Issue595"""
    f = Factory()
    counters = f.test_tick("Test", 1)

    class SampleNode595(StatefulAction):
        ports = (output_port("find_enemy", int),)

        def on_start(self):
            self.set_output("find_enemy", 0)
            return S

    f.registry.register("SampleNode595", SampleNode595)
    tree = f.tree('<Sequence><SampleNode595 find_enemy="{find_enemy}"/><TestA _skipIf="find_enemy==0"/></Sequence>')
    assert tick_while_running(tree, f) == S and counters == [0]


def test_operator_associativity_issue_1029():
    """script_parser_test.cpp ParserTest.OperatorAssociativity_Issue1029"""
    env = Environment(Blackboard())
    for text, result in (("5 - 2 + 1", 4), ("10 - 3 - 2", 5), ("2 + 3 - 1", 4), ("12 / 3 / 2", 2), ("12 / 3 * 2", 8),
                         ("2 + 3 * 4 - 1", 13)):  # fmt: skip
        assert run(env, text) == result, text
    assert run(env, "A:='hello'; B:=' world'; A .. B") == "hello world"
    assert run(env, "A .. ' ' .. B") == "hello  world"


def test_validate_script_large_error_issue_923():
    """script_parser_test.cpp ParserTest.ValidateScriptLargeError_Issue923"""
    chunk = "+6e66>6666.6+66\r6>6;6e62=6+6e66>66666'; en';o';o'; en'; \x7fn\x7fr;6.6+66.H>6+6\x806\x1e;@e66"
    assert validate_script(chunk * 10) is not None


def test_compare_with_negative_number_issue_832():
    """script_parser_test.cpp ParserTest.CompareWithNegativeNumber_Issue832"""
    env = Environment(Blackboard())
    for text, result in (("A:=0; A!=-1", 1), ("A:=-1; A!=-1", 0), ("A:=0; A==-1", 0), ("A:=0; A>-1", 1),
                         ("A:=0; A<-1", 0)):  # fmt: skip
        assert run(env, text) == result, text
    assert validate_script("A:=0; A!=-1") is None and validate_script("A:=0; A>-1") is None
    f = Factory()
    tree = f.tree('<Sequence><Script code=" A:=0 "/><AlwaysSuccess _failureIf="A!=-1"/></Sequence>')
    assert tick_while_running(tree, f) == F


def test_new_line():
    """script_parser_test.cpp ParserTest.NewLine"""
    f = Factory()
    tree = f.tree('<Script code="A:=5;&#10;B:=6"/>')
    assert tick_while_running(tree, f) == S and (tree.blackboard.get("A"), tree.blackboard.get("B")) == (5, 6)


def test_tokenizer_edge_cases():
    """script_parser_test.cpp ParserTest.TokenizerEdgeCases"""
    for text in ("'hello", "0x", "0xG", "3e", "3e+", "", "   ", "\t\n\r"):
        assert validate_script(text) is not None, repr(text)
    assert run(Environment(Blackboard()), "A:='65'; B:='66'; A..B") == "6566"


@pytest.mark.parametrize(
    ("gtest", "cases"),
    [
        ("ChainedComparisons", {"1 < 2 < 3": 1, "3 > 2 > 1": 1, "1 < 2 > 3": 0, "5 == 5 == 5": 1, "5 == 5 != 3": 1,
                                "1 <= 2 <= 3": 1, "3 >= 2 >= 1": 1}),
        ("OperatorPrecedence", {"6 | 3 & 5": 7, "true && (6 | 0)": 1, "false || true && true": 1,
                                "false && true || true": 1, "(2 + 3) * 4": 20, "2 * (3 + 4)": 14}),
        ("UnaryOperators", {"!true": 0, "!false": 1, "!!true": 1, "~0": -1, "-(3 + 2)": -5, "10 + -3": 7}),
        ("TernaryExpressions", {"true ? 1 : 2": 1, "false ? 1 : 2": 2, "true ? 2 + 3 : 10": 5, "false ? 10 : 2 + 3": 5,
                                "3 > 2 ? 'yes' : 'no'": "yes", "3 < 2 ? 'yes' : 'no'": "no"}),
    ],
)  # fmt: skip
def test_expressions(gtest, cases):
    """script_parser_test.cpp ParserTest.<gtest>"""
    env = Environment(Blackboard())
    for text, result in cases.items():
        assert run(env, text) == result, text


def test_multiple_statements():
    """script_parser_test.cpp ParserTest.MultipleStatements"""
    env = Environment(Blackboard())
    run(env, "a:=1;;; b:=2;;")
    assert (env.blackboard.get("a"), env.blackboard.get("b")) == (1, 2)
    assert run(env, "a:=10; b:=20; a+b") == 30
