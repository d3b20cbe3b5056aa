"""Tidy layout (random trees: no overlapping boxes, no crossing links) and the renderers."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from hypothesis import given, settings
from hypothesis import strategies as st

from robot_agent import trees
from robot_agent.bt.builder import build, stub_leaves
from robot_agent.bt.layout import tidy_layout
from robot_agent.bt.render import COLOURS, render
from robot_agent.bt.xml_io import load


class N:
    def __init__(self, w, h, kids):
        self.w, self.h, self.kids = w, h, kids


sizes = st.tuples(st.floats(10, 200), st.floats(10, 60))
random_layout_trees = st.recursive(
    st.builds(lambda s: N(*s, []), sizes),
    lambda kids: st.builds(lambda s, k: N(*s, k), sizes, st.lists(kids, min_size=1, max_size=5)),
    max_leaves=40,
)


def _cross(p1, p2, q1, q2) -> bool:
    """Do segments p1-p2 and q1-q2 cross properly (not merely touching at an end)?"""

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) < 1e-9 else (1 if v > 0 else -1)

    o = [orient(p1, p2, q1), orient(p1, p2, q2), orient(q1, q2, p1), orient(q1, q2, p2)]
    return o[0] * o[1] < 0 and o[2] * o[3] < 0


@settings(max_examples=150, deadline=None)
@given(random_layout_trees)
def test_tidy_layout_never_overlaps_boxes_or_crosses_links(root):
    boxes = tidy_layout(root, lambda n: (n.w, n.h), lambda n: n.kids)
    nodes = list(boxes)
    for i, a in enumerate(nodes):
        for b in nodes[i + 1 :]:
            ba, bb = boxes[a], boxes[b]
            overlap_x = ba.left < bb.right - 1e-6 and bb.left < ba.right - 1e-6
            overlap_y = ba.y < bb.bottom - 1e-6 and bb.y < ba.bottom - 1e-6
            assert not (overlap_x and overlap_y)
        assert boxes[a].left >= 0
    edges = [((boxes[p].x, boxes[p].bottom), (boxes[c].x, boxes[c].y)) for p in nodes for c in p.kids]
    for i, (p1, p2) in enumerate(edges):
        for q1, q2 in edges[i + 1 :]:
            assert not _cross(p1, p2, q1, q2)
    for p in nodes:  # parents centred over their children, children in order
        if p.kids:
            xs = [boxes[c].x for c in p.kids]
            assert xs == sorted(xs)
            assert abs(boxes[p].x - (xs[0] + xs[-1]) / 2) < 1e-6


def robot_tree():
    tree = build(load(trees.path("robot")), leaf_factory=stub_leaves)
    tree.tick()
    return tree


def test_svg_parses_and_carries_the_seed_colours():
    tree = robot_tree()
    svg = render(tree, "svg", tree.snapshot())
    root = ET.fromstring(svg)
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    for word in ("∅", "Emergency", "Keep-alive", "Task selection", "Perception", "CallHelp"):
        assert word in texts
    assert texts.count("CallHelp") == 3
    assert COLOURS[2] in svg  # reached nodes in blue
    lines = list(root.iter("{http://www.w3.org/2000/svg}line"))
    assert {ln.get("stroke") for ln in lines} == {COLOURS[2], "#000000"}  # un-reached links stay black
    assert 'stroke-dasharray="5,3"' in svg  # the twin links
    plain = render(tree, "svg")
    assert COLOURS[2] not in plain


def test_tex_dot_and_txt():
    tree = robot_tree()
    snap = tree.snapshot()
    tex = render(tree, "tex", snap)
    assert tex.startswith("\\documentclass") and tex.rstrip().endswith("\\end{document}")
    assert tex.count("{") == tex.count("}") and "$\\emptyset$" in tex and "btsuccess" in tex
    assert "Keep-alive" in tex and "Task selection" in tex
    dot = render(tree, "dot", snap)
    assert dot.startswith('digraph "Robot" {') and dot.count(" -> ") == len(tree.nodes) + 2  # edges + 2 twin links
    txt = render(tree, "txt", snap)
    assert txt.splitlines()[0] == "∅" and "[Perception]  [SUCCESS]" in txt and "(CanContinue)  [SUCCESS]" in txt
    assert re.search(r"\[ExecuteTask\]$", txt, re.M)  # not reached: no status
