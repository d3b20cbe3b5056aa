"""The namespace hosts' TLS configuration (``fleet.chaos.hosts.tls_configs``): with three hosts, router C is
one of the members the access control trusts, with a certificate of its own name; made with the packaged
script and configuration, no namespace needed."""

from __future__ import annotations

import re
import subprocess

import pytest

from fleet.chaos.hosts import HostsPlan, members_with, tls_configs
from fleet.chaos.netns import Topology


def _members(config: str) -> list[str]:
    (names,) = re.findall(r"cert_common_names: \[([^\]]*)\]", config)
    return [n.strip().strip('"') for n in names.split(",")]


def test_three_hosts_make_router_c_a_member_with_its_own_certificate(tmp_path):
    out = tls_configs(tmp_path, Topology(hosts=("a", "b", "c")), HostsPlan(hosts=3, tls=True))
    for host in "abc":
        config = (out / f"router-{host}.json5").read_text()
        assert {"router-a", "router-b", "router-c"} <= set(_members(config)), _members(config)
    assert f'connect_certificate: "{out}/certs/router-c.pem"' in (out / "router-c.json5").read_text()
    subject = subprocess.run(["openssl", "x509", "-noout", "-subject", "-in", str(out / "certs" / "router-c.pem")],
                             capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert re.search(r"CN\s*=\s*router-c", subject), subject


def test_members_are_added_once_and_a_config_without_the_list_is_refused():
    text = 'cert_common_names: ["router-a", "r1"],'
    assert members_with(text, ["router-a", "router-c"]) == 'cert_common_names: ["router-a", "r1", "router-c"],'
    with pytest.raises(ValueError, match="no cert_common_names list"):
        members_with("{}", ["router-c"])
