"""A chaos run's fault spec: what to inject and when, parsed from text (``btfleet chaos --faults``).

A fault spec is a list of items separated by ``;``:

- message faults, on every process's sends (``protocol.loss.MessageFaults`` behind the
  ``BTFLEET_TEST_FAULTS`` switch, never a patch of Zenoh): ``loss=0.2`` (or ``drop=``), ``delay=0.1``,
  ``reorder=0.05``, ``hold=5`` (sends a delayed message waits), ``topics=announce,bid,award,ack``
  (the default: the auction keys);
- process faults at a simulated time ``T``, ``KIND[:TARGET]@T[:SECONDS]``:
  - ``kill-robot@30``: ``kill -9`` of a robot that holds a task (a seeded choice among the holders;
    ``kill-robot:r2@30`` names one);
  - ``hang-robot@20:5``: ``SIGSTOP``, then ``SIGCONT`` 5 wall seconds later;
  - ``kill-station@40:1``: ``kill -9`` of a station (``s1`` unless named), restarted on the same
    database 1 wall second later;
  - ``restart-world@50:1``: ``kill -9`` of the world, started again 1 wall second later.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from protocol import keys
from protocol.loss import AUCTION_TOPICS, MessageFaults, parse_faults

PROCESS_FAULTS = ("kill-robot", "hang-robot", "kill-station", "restart-world")
#: Defaults of the SECONDS part: how long a robot hangs, how long a station or the world stays down.
DEFAULT_SECONDS = {"kill-robot": 0.0, "hang-robot": 5.0, "kill-station": 1.0, "restart-world": 1.0}


class FaultSpecError(ValueError):
    """A fault spec that cannot be run, naming the item."""


@dataclass(frozen=True)
class ProcessFault:
    kind: str
    at: float
    seconds: float
    target: str | None = None

    def __str__(self) -> str:
        return f"{self.kind}{':' + self.target if self.target else ''}@{self.at:g}:{self.seconds:g}"


@dataclass
class FaultPlan:
    messages: dict[str, float] = field(default_factory=dict)
    topics: tuple[str, ...] = AUCTION_TOPICS
    process: list[ProcessFault] = field(default_factory=list)

    def env(self, seed: int) -> dict[str, str]:
        """The test-only switch that makes every process of the run inject the message faults."""
        if not self.messages:
            return {}
        spec = ",".join(f"{k}={v:g}" for k, v in self.messages.items())
        return {
            "BTFLEET_TEST_FAULTS": spec,
            "BTFLEET_TEST_FAULT_TOPICS": ",".join(self.topics),
            "BTFLEET_TEST_FAULT_SEED": str(seed),
        }

    def __str__(self) -> str:
        parts = [f"{k}={v:g}" for k, v in self.messages.items()]
        if self.messages and self.topics != AUCTION_TOPICS:
            parts.append(f"topics={','.join(self.topics)}")
        return "; ".join(parts + [str(f) for f in self.process]) or "none"


def parse_spec(text: str) -> FaultPlan:
    """Parse a fault spec (see the module docstring); a FaultSpecError names what is wrong."""
    plan = FaultPlan()
    messages: list[str] = []
    for item in filter(None, (t.strip() for t in text.replace("\n", ";").split(";"))):
        if item in ("none", "0"):
            continue
        if "@" in item:
            plan.process.append(_process_fault(item))
            continue
        name, sep, value = item.partition("=")
        if name == "topics" and sep:
            plan.topics = tuple(t.strip() for t in value.split(",") if t.strip())
            unknown = set(plan.topics) - {t.name for t in keys.TOPICS}
            if not plan.topics or unknown:
                raise FaultSpecError(f"fault {item!r}: unknown topic(s) {', '.join(sorted(unknown)) or '(none given)'}")
            continue
        messages.append(item.replace("loss=", "drop=", 1) if name == "loss" else item)
    try:
        plan.messages = parse_faults(",".join(messages))
        MessageFaults(**plan.messages)  # the same checks the processes will make
    except ValueError as exc:
        raise FaultSpecError(str(exc)) from None
    plan.process.sort(key=lambda f: f.at)
    return plan


def _process_fault(item: str) -> ProcessFault:
    head, _, when = item.partition("@")
    kind, _, target = head.partition(":")
    if kind not in PROCESS_FAULTS:
        raise FaultSpecError(f"fault {item!r}: unknown kind {kind!r} (use {', '.join(PROCESS_FAULTS)})")
    at_text, _, seconds_text = when.partition(":")
    try:
        at = float(at_text)
        seconds = float(seconds_text) if seconds_text else DEFAULT_SECONDS[kind]
    except ValueError:
        raise FaultSpecError(f"fault {item!r}: expected {kind}[:ID]@SIM_SECONDS[:WALL_SECONDS]") from None
    if not (0 <= at <= 1e7 and 0 <= seconds <= 3600):
        raise FaultSpecError(f"fault {item!r}: time {at:g} or duration {seconds:g} s is out of range")
    if target:
        try:
            keys.check_name("process id", target)
        except keys.KeyGrammarError as exc:
            raise FaultSpecError(f"fault {item!r}: {exc}") from None
    return ProcessFault(kind, at, seconds, target or None)
