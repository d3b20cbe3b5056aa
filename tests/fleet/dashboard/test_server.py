"""The dashboard process without a browser: exposure rules, Host/Origin/token checks, the studio API,
and that it never publishes anything to the fleet."""

from __future__ import annotations

import json
import subprocess
import urllib.error
import urllib.request

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from protocol.transport import Node, TransportSettings
from tests.conftest import btfleet_cmd, free_port, read_line_with, wait_for

pytestmark = pytest.mark.e2e


def get(url: str, headers: dict | None = None, data: bytes | None = None) -> tuple[int, str, dict]:
    req = urllib.request.Request(url, data=data, headers=headers or {}, method="POST" if data is not None else "GET")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read().decode(), dict(r.headers)
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode(), dict(exc.headers)


def test_binding_beyond_loopback_needs_a_flag_and_a_token():
    for args, needle in [
        (["--host", "0.0.0.0"], "--allow-remote"),
        (["--host", "0.0.0.0", "--allow-remote"], "--token"),
        (["--host", "0.0.0.0", "--allow-remote", "--token", "short"], "at least 16"),
    ]:
        result = subprocess.run(
            btfleet_cmd("dashboard", "--port", "0", *args), capture_output=True, text=True, timeout=60
        )
        assert result.returncode == 2, result
        assert needle in result.stderr


def test_loopback_guard_studio_api_and_listen_only(dashboard, router_endpoint, fleet):
    url = dashboard()
    status, body, _ = get(url + "api/config")
    assert status == 200 and json.loads(body)["fleet"] == fleet and json.loads(body)["studio"] is True
    # DNS rebinding: a page of another name that resolves to 127.0.0.1 is refused
    assert get(url + "api/state", {"Host": "attacker.example:80"})[0] == 400
    # a page of another origin may not open the live socket nor POST
    with pytest.raises(InvalidStatus):
        connect(url.replace("http", "ws") + "ws", origin="http://attacker.example").close()
    assert get(url + "studio/api/parse", {"Origin": "http://attacker.example"}, b"{}")[0] == 403
    # the studio API: clear errors for bad input, problems with file and line for bad trees
    status, body, _ = get(url + "studio/api/parse", {}, b"not json")
    assert status == 400 and "not JSON" in json.loads(body)["error"]
    bad = json.dumps({"xml": '<root BTCPP_format="4"><BehaviorTree ID="A"><Sequence/></BehaviorTree></root>'})
    status, body, _ = get(url + "studio/api/parse", {}, bad.encode())
    assert status == 200
    assert [p["text"] for p in json.loads(body)["problems"]] == [
        "studio.xml:1: control node 'Sequence' needs at least one child, it has 0"
    ]
    status, body, _ = get(url + "studio/api/xml", {}, json.dumps({"doc": {"trees": "x"}}).encode())
    assert "trees: the document needs at least one tree" in json.loads(body)["problems"][0]["message"]
    status, body, _ = get(url + "api/robots/bad%20id/tree?refresh=1")
    assert status == 400 and "invalid robot id" in json.loads(body)["error"]
    # listen only: nothing the dashboard does reaches the fleet
    spy = Node(TransportSettings(mode="client", connect=[router_endpoint]), fleet, "client", "spy")
    try:
        spy.subscribe(f"btfleet/{fleet}/client/dashboard/**")
        spy.subscribe(f"btfleet/{fleet}/robot/dashboard/**")
        with connect(url.replace("http", "ws") + "ws") as ws:
            ws.send(json.dumps({"op": "publish", "topic": "cmd_vel", "v": 1.0}))
            first = json.loads(ws.recv(timeout=5))
            assert first["type"] == "update" and "map" in first["sections"]
        assert spy.inbox.wait(0.5) is False and len(spy.inbox) == 0
    finally:
        spy.close()


def test_token_when_exposed(spawn, router_endpoint, fleet):
    token = "s3cret-token-0123456789"
    port = free_port()
    proc = spawn(
        btfleet_cmd(
            "dashboard",
            "--fleet",
            fleet,
            "--connect",
            router_endpoint,
            "--host",
            "0.0.0.0",
            "--port",
            str(port),
            "--allow-remote",
            "--token",
            token,
        )
    )
    read_line_with(proc, "dashboard ready", timeout=20)
    base = f"http://127.0.0.1:{port}/"
    status, body, _ = get(base + "api/state")
    assert status == 401 and "token" in body
    assert get(base + "api/state", {"Authorization": "Bearer wrong-token-0123456789"})[0] == 401
    assert get(base + "api/state", {"Authorization": f"Bearer {token}"})[0] == 200
    status, _, headers = get(base + f"?token={token}")
    assert status == 200 and "btfleet_dashboard=" in headers.get("set-cookie", "")
    cookie = headers["set-cookie"].split(";")[0]
    assert get(base + "api/config", {"Cookie": cookie})[0] == 200
    with pytest.raises(InvalidStatus):
        connect(f"ws://127.0.0.1:{port}/ws").close()
    with connect(f"ws://127.0.0.1:{port}/ws", additional_headers={"Cookie": cookie}) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "update"
    wait_for(lambda: proc.poll() is None, what="the dashboard still running")
