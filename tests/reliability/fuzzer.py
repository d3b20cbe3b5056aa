"""Fuzzing a running btfleet process over real Zenoh: find its inputs, send it bad payloads, read its counters.

``discover`` finds every key a process listens on by asking Zenoh, for each topic of
``protocol.keys.TOPICS`` and each role that speaks it, whether a publisher (or a querier, for
queryables) on that key has a matching subscriber (queryable). So a subscriber a process adds later is
fuzzed without anyone editing a list.

``Fuzzer.send`` puts a batch of payloads on one key (blocking congestion control, so none is dropped on
the way), or asks a queryable with each and collects the answers.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass

import zenoh

from protocol.codec import ProtocolError, decode, encode
from protocol.keys import TOPICS, WORLD_ID, Keys, Topic
from protocol.messages import ErrorReply
from tests.reliability.payloads import valid_messages

#: The speaker id the fuzzer claims on keys of robots, stations and clients.
SPEAKER = "fz1"
#: Queries in flight at once.
WINDOW = 32


@dataclass(frozen=True)
class Target:
    """One input of a process: a key it subscribes to, or a queryable it serves."""

    key: str
    topic: Topic
    role: str
    speaker: str
    query: bool

    @property
    def name(self) -> str:
        return f"{self.role}/{self.topic.name}" + ("?" if self.query else "")


def candidates(keys: Keys, target_role: str, target_id: str) -> list[Target]:
    """Every key of the fleet a process (``target_role``/``target_id``) could possibly listen on."""
    out = []
    for topic in TOPICS:
        for role in topic.roles:
            if topic.reply is not None:
                if role == target_role:
                    out.append(Target(keys.key(topic, target_id, None, role), topic, role, target_id, True))
                continue
            speaker = WORLD_ID if role == "world" else SPEAKER
            subject = target_id if topic.subject else None
            out.append(Target(keys.key(topic, speaker, subject, role), topic, role, speaker, False))
    return out


def discover(session: zenoh.Session, keys: Keys, target_role: str, target_id: str, settle: float = 0.3) -> list[Target]:
    """The candidates that have a matching subscriber or queryable (only the target may be connected)."""
    cands = candidates(keys, target_role, target_id)
    handles = [
        session.declare_querier(c.key) if c.query else session.declare_publisher(c.key) for c in cands
    ]  # fmt: skip
    deadline = time.monotonic() + 10
    found: list[Target] = []
    previous = None
    while time.monotonic() < deadline:  # declarations arrive over a while: wait until the set is stable
        time.sleep(settle)
        found = [c for c, h in zip(cands, handles, strict=True) if h.matching_status.matching]
        if found and found == previous:
            break
        previous = found
    for h in handles:
        h.undeclare()
    return found


class Fuzzer:
    """Sends payloads to one process's inputs from its own client session."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self.sent = 0
        self._publishers: dict[str, zenoh.Publisher] = {}

    def send(
        self, target: Target, payloads: list[bytes], query_timeout: float = 5.0, expect_refusal: bool = True
    ) -> list[str]:
        """Put (or query with) every payload; for queries, return the problems with the answers
        (with ``expect_refusal``: every answer must be an ErrorReply; else: there must be one answer)."""
        if not target.query:
            pub = self._publishers.get(target.key)
            if pub is None:
                pub = self._publishers[target.key] = self.session.declare_publisher(
                    target.key, congestion_control=zenoh.CongestionControl.BLOCK
                )
            for p in payloads:
                pub.put(p)
            self.sent += len(payloads)
            return []
        return self._ask_all(target, payloads, query_timeout, expect_refusal)

    def _ask_all(self, target: Target, payloads: list[bytes], timeout: float, expect_refusal: bool) -> list[str]:
        """Ask with every payload, ``WINDOW`` queries in flight at once; the problems with the answers."""
        window = threading.Semaphore(WINDOW)
        lock = threading.Lock()
        problems: list[str] = []
        pending = threading.Event()
        left = [len(payloads)]

        def ask(payload: bytes) -> None:
            answers: list = []

            def done() -> None:
                problem = _refusal_problem(answers, target) if expect_refusal else _answer_problem(answers, target)
                with lock:
                    if problem:
                        problems.append(problem)
                    left[0] -= 1
                    if left[0] == 0:
                        pending.set()
                window.release()

            window.acquire()
            self.session.get(
                target.key, zenoh.handlers.Callback(answers.append, done), payload=payload, timeout=timeout
            )

        if not payloads:
            return []
        for p in payloads:
            ask(p)
            self.sent += 1
        pending.wait(timeout + 30)
        return problems if left[0] == 0 else [*problems, f"{target.name}: {left[0]} queries never finished"]

    def close(self) -> None:
        for pub in self._publishers.values():
            pub.undeclare()
        self._publishers.clear()


def _answer_problem(answers: list, target: Target) -> str | None:
    if len(answers) != 1 or answers[0].ok is None:
        return f"{target.name}: {len(answers)} answers (or an error) to a valid request"
    return None


def _refusal_problem(answers: list, target: Target) -> str | None:
    """None when the queryable refused a bad request with an ErrorReply naming why."""
    if len(answers) != 1:
        return f"{target.name}: {len(answers)} answers to a bad request"
    reply = answers[0]
    if reply.ok is None:
        return f"{target.name}: query error {reply.err.payload.to_string()}"
    data = reply.ok.payload.to_bytes()
    try:
        err = decode(data, ErrorReply)
    except ProtocolError:
        return f"{target.name}: a bad request was answered with a {target.topic.reply.__name__}"
    return None if err.error else f"{target.name}: an ErrorReply without a reason"


def rss_kb(pid: int) -> int:
    """The resident set size of a process, in KiB (Linux)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for {pid}")


def extra(n: int) -> int:
    """How many impostors or valid random messages go with ``n`` bad payloads per key (hypothesis draws
    each one, so the long run caps them)."""
    return min(n // 4, 500)


def long_run() -> bool:
    return per_key(0) > 0


def per_key(default: int, long_run: int = 10_000) -> int:
    """Inputs per key: ``default`` in CI, ``long_run`` with ``BTFLEET_FUZZ_LONG=1`` (or a number)."""
    value = os.environ.get("BTFLEET_FUZZ_LONG", "")
    if not value or value == "0":
        return default
    return long_run if value.lower() in ("1", "true", "yes") else int(value)


#: Inputs per key: 300 in CI, more in a long run (``BTFLEET_FUZZ_LONG``).
PER_KEY = per_key(300)
#: The inputs go in this many parts; VmRSS after the first half of them must hardly grow by the end.
PARTS = 2 if PER_KEY <= 1000 else 4


def in_parts(fuzz: Fuzzer, corpus: dict[Target, list[bytes]], pid: int, rss: list[int]):
    """Send every key's payloads in ``PARTS`` parts (part k of every key before part k + 1 of any), yielding
    (target, batch size) after each batch is sent; the VmRSS of ``pid`` after each part goes to ``rss``."""
    for part in range(PARTS):
        for target, payloads in corpus.items():
            batch = payloads[part::PARTS]
            problems = fuzz.send(target, batch)
            assert not problems, problems[:5]
            yield target, len(batch)
        rss.append(rss_kb(pid))


def assert_settled(rss: list[int], slack_kb: int, who: str) -> None:
    """The memory of the fuzzed process stopped growing after the first half of the inputs."""
    assert rss[-1] - rss[PARTS // 2 - 1] < slack_kb, f"{who} RSS grew {rss} KiB: it kept growing after the first half"


def send_valid(fuzz: Fuzzer, targets: list[Target], skip=()) -> None:
    """Valid messages with random contents (absurd but in-range values) on every target whose topic is not
    in ``skip``: they must not break a handler."""
    for i, t in enumerate(targets):
        if t.topic not in skip:
            fuzz.send(
                t, [encode(m) for m in valid_messages(t.topic.type, extra(PER_KEY), seed=i)], expect_refusal=False
            )
