"""Payloads written by protocol 1.0 must keep decoding for as long as the major version is 1.

``tests/protocol/fixtures/protocol_v1_0/`` holds one frozen payload per message, written
once by ``python -m tests.test_protocol_versions``. New fields need defaults, or
these old payloads stop decoding and this test fails.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from protocol import MESSAGES, decode
from tests.strategies import minimal, required_only_payload

FIXTURES = Path(__file__).parent / "fixtures" / "protocol_v1_0"


@pytest.mark.parametrize("msg_type", MESSAGES, ids=lambda m: m.__name__)
def test_v1_0_payload_still_decodes(msg_type):
    path = FIXTURES / f"{msg_type.__name__}.msgpack"
    if not path.exists():
        pytest.fail(f"{path} is missing: every message needs a frozen 1.0 payload (only new messages may add one)")
    decoded = decode(path.read_bytes(), msg_type)
    assert decoded == minimal(msg_type)


def _freeze() -> None:
    FIXTURES.mkdir(parents=True, exist_ok=True)
    for msg_type in MESSAGES:
        path = FIXTURES / f"{msg_type.__name__}.msgpack"
        if not path.exists():
            path.write_bytes(required_only_payload(msg_type))
            print("froze", path)


if __name__ == "__main__":
    _freeze()
