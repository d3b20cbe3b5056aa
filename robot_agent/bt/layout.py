"""Tidy tree layout (Reingold-Tilford with contours): the seed's "Auto arrange".

Each subtree is laid out on its own, then siblings are pushed apart, left to right, just far enough that
at every depth the left contour of the next subtree clears the right contour of those already placed
(plus a gap); a parent sits centred over its first and last child. Rows are as tall as their tallest box.
So boxes never overlap, and since siblings keep their order and subtrees never interleave, no two links
cross. Boxes may have any width, which Walker's fixed-size formulation does not allow.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Box:
    """A laid-out node: centre ``x``, top ``y``, width ``w``, height ``h``; ``depth`` is its row."""

    x: float
    y: float
    w: float
    h: float
    depth: int

    @property
    def left(self) -> float:
        return self.x - self.w / 2

    @property
    def right(self) -> float:
        return self.x + self.w / 2

    @property
    def bottom(self) -> float:
        return self.y + self.h


def tidy_layout(
    root: Hashable,
    size: Callable[[Hashable], tuple[float, float]],
    children: Callable[[Hashable], Sequence[Hashable]],
    hgap: float = 16.0,
    vgap: float = 36.0,
    margin: float = 10.0,
) -> dict[Hashable, Box]:
    """Boxes for ``root`` and everything below it, all inside the positive quadrant."""
    rel: dict[Hashable, float] = {}  # x of a node relative to its parent
    depth_of: dict[Hashable, int] = {}

    def place(node, depth: int) -> tuple[list[float], list[float]]:
        """Lay out ``node``'s subtree with ``node`` at x=0; returns its left and right contours per depth."""
        depth_of[node] = depth
        w, _ = size(node)
        kids = list(children(node))
        if not kids:
            return [-w / 2], [w / 2]
        offsets: list[float] = []
        acc_left: list[float] = []
        acc_right: list[float] = []
        for kid in kids:
            left, right = place(kid, depth + 1)
            if not offsets:
                off = 0.0
            else:
                common = min(len(left), len(acc_right))
                off = max(acc_right[d] - left[d] + hgap for d in range(common))
            offsets.append(off)
            for d in range(len(left)):
                if d < len(acc_left):
                    acc_right[d] = max(acc_right[d], right[d] + off)
                else:
                    acc_left.append(left[d] + off)
                    acc_right.append(right[d] + off)
        mid = (offsets[0] + offsets[-1]) / 2
        for kid, off in zip(kids, offsets, strict=True):
            rel[kid] = off - mid
        return [-w / 2, *(v - mid for v in acc_left)], [w / 2, *(v - mid for v in acc_right)]

    left, _ = place(root, 0)
    rows: dict[int, float] = {}
    for node, depth in depth_of.items():
        rows[depth] = max(rows.get(depth, 0.0), size(node)[1])
    tops = [margin]
    for d in range(1, len(rows)):
        tops.append(tops[-1] + rows[d - 1] + vgap)
    shift = margin - min(left)
    boxes: dict[Hashable, Box] = {}
    stack = [(root, shift)]
    while stack:
        node, x = stack.pop()
        w, h = size(node)
        d = depth_of[node]
        # centre shorter boxes vertically in their row so links stay short and straight
        boxes[node] = Box(x, tops[d] + (rows[d] - h) / 2, w, h, d)
        stack.extend((kid, x + rel[kid]) for kid in children(node))
    return boxes


def extent(boxes: dict[Hashable, Box], margin: float = 10.0) -> tuple[float, float]:
    """Width and height of the drawing."""
    return max(b.right for b in boxes.values()) + margin, max(b.bottom for b in boxes.values()) + margin
