"""Random trees of the built-ins that BehaviorTree.CPP 4.8 (behaviortreepy) and btfleet both ship.

A tree is XML plus a script per leaf: ``Leaf`` nodes return the statuses of their script in turn (one
per tick of the leaf, cycling), so both engines see the same leaves. Scripts, ``ScriptCondition`` and
the pre/post-condition attributes read and write the integer entry ``x`` (0 at the start). Trees are
valid for both loaders: thresholds fit their Parallel, IfThenElse/WhileDoElse have 2 or 3 children, a
ReactiveSequence has at most one AsyncSequence child. No timing node (Timeout, Delay, Sleep): the
reference runs on the wall clock.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

CONTROLS = (
    "Sequence",
    "ReactiveSequence",
    "SequenceWithMemory",
    "Fallback",
    "ReactiveFallback",
    "AsyncSequence",
    "AsyncFallback",
    "Parallel",
    "ParallelAll",
    "IfThenElse",
    "WhileDoElse",
    "Switch2",
)
DECORATORS = (
    "Inverter",
    "ForceSuccess",
    "ForceFailure",
    "Repeat",
    "RetryUntilSuccessful",
    "KeepRunningUntilFailure",
    "RunOnce",
    "Precondition",
)
PRE = ('_skipIf="x &gt; 2"', '_successIf="x == 1"', '_failureIf="x == 3"', '_while="x &lt; 4"')
POST = ('_onSuccess="x += 1"', '_onFailure="x -= 1"', '_post="y := x"', '_onHalted="x := 0"')
STATUSES = ("SUCCESS", "FAILURE", "RUNNING")
#: The ports drawn for a node kind (its random source, its number of children), as XML attributes.
PORTS = {
    "Repeat": lambda r, n: f' num_cycles="{r.randint(0, 3)}"',
    "RetryUntilSuccessful": lambda r, n: f' num_attempts="{r.randint(0, 3)}"',
    "RunOnce": lambda r, n: f' then_skip="{r.choice(("true", "false"))}"',
    "Precondition": lambda r, n: (
        f' if="{r.choice(("x &lt; 2", "x == 0", "true"))}" else="{r.choice(("FAILURE", "SUCCESS", "SKIPPED"))}"'
    ),
    "Parallel": lambda r, n: f' success_count="{r.randint(-1, n)}" failure_count="{r.randint(-1, n)}"',
    "ParallelAll": lambda r, n: f' max_failures="{r.randint(-1, n)}"',
    "Switch2": lambda r, n: f' variable="{r.choice(("1", "2", "3"))}" case_1="1" case_2="2"',
}


@dataclass
class Case:
    """One random tree: its XML, the leaf scripts (name -> statuses) and how many ticks to run."""

    seed: int
    xml: str
    scripts: dict[str, list[str]] = field(default_factory=dict)
    ticks: int = 8


class _Gen:
    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.scripts: dict[str, list[str]] = {}

    def attrs(self) -> str:
        r = self.rng
        out = []
        if r.random() < 0.12:
            out.append(r.choice(PRE))
        if r.random() < 0.10:
            out.append(r.choice(POST))
        return "".join(" " + a for a in out)

    def leaf(self) -> str:
        r = self.rng
        roll = r.random()
        if roll < 0.72:
            name = f"L{len(self.scripts)}"
            self.scripts[name] = [r.choices(STATUSES, (4, 3, 3))[0] for _ in range(r.randint(1, 4))]
            return f'<Leaf name="{name}"{self.attrs()}/>'
        if roll < 0.80:
            return f"<{r.choice(('AlwaysSuccess', 'AlwaysFailure'))}{self.attrs()}/>"
        if roll < 0.90:
            return f'<Script code="{r.choice(("x += 1", "x -= 1", "x := 0", "x := 2"))}"{self.attrs()}/>'
        return f'<ScriptCondition code="{r.choice(("x &lt; 2", "x == 1", "x &gt;= 0"))}"{self.attrs()}/>'

    def node(self, depth: int) -> str:
        r = self.rng
        if depth <= 0 or r.random() < 0.25:
            return self.leaf()
        if r.random() < 0.35:
            return self.decorator(depth)
        return self.control(depth)

    def decorator(self, depth: int) -> str:
        r = self.rng
        kind = r.choice(DECORATORS)
        ports = PORTS[kind](r, 0) if kind in PORTS else ""
        return f"<{kind}{ports}{self.attrs()}>{self.node(depth - 1)}</{kind}>"

    def control(self, depth: int) -> str:
        r = self.rng
        kind = r.choice(CONTROLS)
        if kind in ("IfThenElse", "WhileDoElse"):
            n = r.randint(2, 3)
        elif kind == "Switch2":
            n = 3
        else:
            n = r.randint(1, 4)
        kids = [self.node(depth - 1) for _ in range(n)]
        if kind == "ReactiveSequence":
            seen = False
            for i, kid in enumerate(kids):
                if kid.startswith("<AsyncSequence"):
                    if seen:
                        kids[i] = f"<Sequence{kid[len('<AsyncSequence') : -len('</AsyncSequence>')]}</Sequence>"
                    seen = True
        ports = PORTS[kind](r, n) if kind in PORTS else ""
        return f"<{kind}{ports}{self.attrs()}>{''.join(kids)}</{kind}>"


def random_case(seed: int, depth: int = 4, ticks: int = 8) -> Case:
    """The tree for ``seed`` (the same seed gives the same tree)."""
    gen = _Gen(random.Random(seed))
    body = gen.control(depth) if gen.rng.random() < 0.85 else gen.node(depth)
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="Main">{body}</BehaviorTree></root>'
    return Case(seed, xml, gen.scripts, ticks)
