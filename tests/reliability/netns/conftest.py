"""Fixtures for the tests over network-namespace hosts: the namespaces are made by the test and always
removed by its finalizer, even when the test fails. Where root or ``ip netns`` is missing the tests fail
with the reason (they never skip: CI has both)."""

from __future__ import annotations

import pytest

from fleet.chaos.netns import NetnsError, Topology, require


@pytest.fixture
def netns_ok() -> None:
    """Root, ``ip netns`` and nftables are here, or the test fails saying which is missing."""
    try:
        require(nft=True)
    except NetnsError as exc:
        pytest.fail(f"the netns tests need root, iproute2 and nftables: {exc}", pytrace=False)


@pytest.fixture
def hosts2(netns_ok, request):
    """Hosts A and B on one bridge (198.18.7.1 and .2); removed at the end whatever happened."""
    topo = Topology(("a", "b"), tag=f"{__import__('os').getpid()}t")
    request.addfinalizer(topo.down)
    return topo.up()
