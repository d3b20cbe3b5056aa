"""``deploy/zenoh-router.json5`` is accepted by a real Zenoh router, and its TLS and access control do what it says.

With test certificates from ``deploy/certs/make-test-certs.sh``, ``btfleet router --config``
serves loopback TCP and mutual TLS. A TLS client whose certificate names a fleet member
publishes awards, velocity commands, transfers and help calls that reach the fleet; one with any
other CA-signed certificate may watch but none of those arrive. A session without a client
certificate, with one from another CA, or over plain TCP cannot connect to the TLS listener at all.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time

import pytest
import zenoh

from protocol import keys
from protocol.messages import Award, HelpCall, HelpReason, Point, Pose, Task, TaskHeader, TaskTransfer, VelocityCommand
from protocol.transport import EXIT_CONFIG, Node, TransportError, TransportSettings
from tests.conftest import REPO, btfleet_cmd, free_port, read_line_with, wait_for

DEPLOY = REPO / "deploy"


@pytest.mark.parametrize("name", ["zenoh-router.json5", "zenoh-client.json5"])
def test_config_files_are_valid_zenoh_configuration(name):
    cfg = zenoh.Config.from_file(str(DEPLOY / name))
    assert json.loads(cfg.get_json("transport/link/tls/enable_mtls")) is True
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False


def test_router_config_has_access_control_for_the_protected_keys():
    cfg = zenoh.Config.from_file(str(DEPLOY / "zenoh-router.json5"))
    acl = json.loads(cfg.get_json("access_control"))
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    # Only the member rule lets a put in; observers get subscriptions and read-only queries.
    ingress_puts = [r for r in acl["rules"] if "put" in r["messages"] and "ingress" in r["flows"]]
    assert [r["id"] for r in ingress_puts] == ["member-all"]
    policies = {p["id"]: p for p in acl["policies"]}
    assert policies["members"]["rules"] == ["member-all"] and "anyone" not in policies["members"]["subjects"]
    assert "btfleet/*/station/*/submit" not in rules["observer-read-queries"]["key_exprs"]


def test_bad_config_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.json5"
    bad.write_text((DEPLOY / "zenoh-router.json5").read_text().replace("enable_mtls", "enable_mtlz"))
    result = subprocess.run(btfleet_cmd("router", "--config", str(bad)), capture_output=True, text=True, timeout=30)
    assert result.returncode == EXIT_CONFIG and "unknown field `enable_mtlz`" in result.stderr
    assert "Traceback" not in result.stderr
    with pytest.raises(TransportError, match="bad Zenoh configuration file"):
        TransportSettings(config_file=str(bad)).zenoh_config()


@pytest.fixture
def certs(tmp_path):
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    out = tmp_path / "deploy" / "certs"
    subprocess.run(
        ["bash", str(DEPLOY / "certs/make-test-certs.sh"), str(out), "r1", "visitor"], check=True, timeout=60
    )
    return tmp_path


def _tls_client(certs_dir, cn: str, endpoint: str, fleet: str, role: str, id_: str) -> Node:
    """A Node that joins over mutual TLS with the certificate of ``cn``, starting from deploy/zenoh-client.json5."""
    for suffix in (".pem", "-key.pem"):
        shutil.copy(certs_dir / f"{cn}{suffix}", certs_dir / f"client{suffix}")
    # The client file's relative certificate paths are read when the session opens (cwd: the test's dir).
    return Node(TransportSettings(connect=[endpoint], config_file=str(DEPLOY / "zenoh-client.json5")), fleet, role, id_)


@pytest.mark.e2e
def test_tls_router_lets_members_publish_and_only_lets_others_watch(certs, fleet, monkeypatch):
    monkeypatch.chdir(certs)
    tcp, tls = f"tcp/127.0.0.1:{free_port()}", f"tls/127.0.0.1:{free_port()}"
    # The router reads deploy/certs/* relative to its working directory, as under systemd.
    router = subprocess.Popen(
        btfleet_cmd("router", "--config", str(DEPLOY / "zenoh-router.json5"), "--listen", tcp, "--listen", tls),
        cwd=certs,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        read_line_with(router, "router ready", timeout=20)
        _check_access(certs, fleet, tcp, tls)
        _check_unauthenticated(certs, fleet, tls)
    finally:
        router.terminate()
        try:
            router.wait(5)
        except subprocess.TimeoutExpired:
            router.kill()
            router.wait()


def _check_access(certs, fleet: str, tcp: str, tls: str) -> None:
    local = Node(TransportSettings(connect=[tcp]), fleet, "client", "watcher")  # loopback TCP: this host
    local.subscribe(local.keys.everything())
    member = _tls_client(certs / "deploy/certs", "r1", tls, fleet, "robot", "r1")
    visitor = _tls_client(certs / "deploy/certs", "visitor", tls, fleet, "robot", "r9")
    visitor.subscribe(visitor.keys.everything())
    seen: list[str] = []
    try:
        award = Award(auction_id="s1-0001", round=0, task_id="s1-0001", robot="r2", auctioneer="r1")

        def member_heard():
            member.publish(keys.AWARD, award, subject="r2")
            seen.extend(e.key for e in local.inbox.drain() if hasattr(e, "key"))
            return any(k.endswith("/robot/r1/award/r2") for k in seen)

        wait_for(member_heard, timeout=15, interval=0.1, what="a member's award to reach the fleet")
        for _ in range(10):
            for node, me in ((visitor, "r9"), (member, "r1")):
                node.publish(keys.AWARD, award, subject="r2")
                node.publish(keys.CMD_VEL, VelocityCommand(robot=me, v=0.5, w=0.0))
                node.publish(keys.TRANSFER, _transfer(me), subject="r2")
                node.publish(keys.HELP, HelpCall(robot=me, pose=Pose(x=1, y=1), reason=HelpReason.BATTERY))
            time.sleep(0.05)
        time.sleep(0.5)
        seen.extend(e.key for e in local.inbox.drain() if hasattr(e, "key"))
        for topic in ("cmd_vel", "transfer/r2", "help"):
            assert any(k.endswith(f"/robot/r1/{topic}") for k in seen), f"members may publish {topic}"
        assert not [k for k in seen if "/robot/r9/" in k], f"a non-member's messages got through: {seen}"
        # The visitor may still watch: it hears what members say.
        heard = [e.key for e in visitor.inbox.drain() if hasattr(e, "key")]
        assert any(k.endswith("/robot/r1/cmd_vel") for k in heard)
    finally:
        for node in (visitor, member, local):
            node.close()


def _transfer(robot: str) -> TaskTransfer:
    header = TaskHeader(id="s1-0001", auctioneer=robot, start=Point(x=1, y=1), goal=Point(x=2, y=2))
    task = Task(header=header)
    return TaskTransfer(auction_id="s1-0001/r2", round=2, from_robot=robot, to_robot="r2", task=task)


def _check_unauthenticated(certs, fleet: str, tls: str) -> None:
    """A session without a client certificate, or with one from another CA, cannot even connect."""
    ca = certs / "deploy/certs/ca.pem"
    no_cert = certs / "no-cert.json5"
    no_cert.write_text(json.dumps({"mode": "client", "transport": {"link": {"tls": {"root_ca_certificate": str(ca)}}}}))
    with pytest.raises(TransportError, match="cannot open a Zenoh client session"):
        Node(TransportSettings(connect=[tls], config_file=str(no_cert)), fleet, "robot", "r1").close()
    other = certs / "other-ca"
    subprocess.run(["bash", str(DEPLOY / "certs/make-test-certs.sh"), str(other), "r1"], check=True, timeout=60)
    forged = certs / "forged.json5"
    tls_cfg = {
        "root_ca_certificate": str(ca),
        "connect_certificate": str(other / "r1.pem"),
        "connect_private_key": str(other / "r1-key.pem"),
        "enable_mtls": True,
    }
    forged.write_text(json.dumps({"mode": "client", "transport": {"link": {"tls": tls_cfg}}}))
    with pytest.raises(TransportError, match="cannot open a Zenoh client session"):
        Node(TransportSettings(connect=[tls], config_file=str(forged)), fleet, "robot", "r1").close()
    # The control: the same file with the fleet CA's own r1 certificate connects.
    issued = certs / "deploy/certs"
    tls_cfg.update(connect_certificate=str(issued / "r1.pem"), connect_private_key=str(issued / "r1-key.pem"))
    good = certs / "good.json5"
    good.write_text(json.dumps({"mode": "client", "transport": {"link": {"tls": tls_cfg}}}))
    Node(TransportSettings(connect=[tls], config_file=str(good)), fleet, "robot", "r1").close()
    # Plain TCP on the TLS port is no way in either.
    plain = tls.replace("tls/", "tcp/")
    with pytest.raises(TransportError):
        Node(TransportSettings(connect=[plain]), fleet, "robot", "r1").close()
