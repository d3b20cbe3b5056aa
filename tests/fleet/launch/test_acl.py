"""``btfleet deploy acl`` and ``btfleet up --acl``: the members of fleet files, the generated configuration, and a
whole fleet over mutual TLS that completes its tasks through it.

The fleet (a lockstep world on the hall map, station s1, robots r1 and r2) runs under ``btfleet up``; every
member shows its own certificate, and the operator submits and lists tasks with its own. The permissions
table of docs/security.md is the generated one.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time

import pytest
import zenoh

from fleet.launch import acl, fleetfile
from protocol import keys
from tests.conftest import REPO, btfleet_cmd, free_port, wait_for
from tests.fleet.launch.conftest import btfleet, by_name, ps_json, write_fleet
from tests.fleet.launch.fleetfiles import fleet_toml, ready
from tests.fleet.launch.tlsfleet import fleet_file, make_certs, tls_node

HALL = REPO / "tests" / "robot_agent" / "maps" / "hall.toml"


def _plan(tmp_path, text: str):
    path = tmp_path / "f.toml"
    path.write_text(text)
    return fleetfile.load(path, cwd=tmp_path)


def test_members_come_from_the_command_lines(tmp_path):
    plan = _plan(tmp_path, """name = "m"
[process.router]
command = "btfleet router"
[process.world]
command = "btfleet world --map paper"
[process.hq]
command = "btfleet station --pose 1,1 --id s7"
[process.robot]
instances = ["r1", "r2"]
command = "btfleet robot --id={instance}"
[process.lean]
command = "python -m robot_agent --id r9 --fleet other"
""")  # fmt: skip
    found = acl.members([plan])
    assert [(m.fleet, m.role, m.id, m.cn) for m in found] == [
        ("m", "world", "main", "world"), ("m", "station", "s7", "s7"), ("m", "robot", "r1", "r1"),
        ("m", "robot", "r2", "r2"), ("other", "robot", "r9", "r9"),
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("body", "error"),
    [
        ('[process.a]\ncommand = "btfleet station --pose 1,1"', "a station needs --id ID"),
        ('[process.a]\ncommand = "btfleet robot --id world"\n[process.w]\ncommand = "btfleet world"',
         "would share the certificate name 'world'"),
        ('[process.a]\ncommand = "btfleet robot --id x1"\n[process.b]\ncommand = "btfleet station --id x1 --pose 1,1"',
         "would share the certificate name 'x1'"),
        ('[process.a]\ncommand = "btfleet router"', "runs no world, station or robot"),
    ],
)  # fmt: skip
def test_a_fleet_that_cannot_have_an_access_control_is_a_one_line_error(tmp_path, body, error):
    path = tmp_path / "f.toml"
    path.write_text(f'name = "m"\n{body}\n')
    result = subprocess.run(btfleet_cmd("deploy", "acl", str(path), "-o", str(tmp_path / "out.json5")),
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)  # fmt: skip
    assert result.returncode == 2 and error in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "out.json5").exists()


def test_an_operator_or_observer_name_may_not_be_a_members(tmp_path):
    path = fleet_file(tmp_path / "f.toml", "m", ["r1"], ["s1"])
    result = subprocess.run(btfleet_cmd("deploy", "acl", str(path), "-o", "x.json5", "--observer", "r1"),
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)  # fmt: skip
    assert result.returncode == 2 and "--observer 'r1' is also the certificate name of a fleet member" in result.stderr


def test_the_generated_configuration_is_zenohs_and_grants_what_the_rules_say(tmp_path):
    path = fleet_file(tmp_path / "f.toml", "m", ["r1", "r2"], ["s1"])
    result = subprocess.run(btfleet_cmd("deploy", "acl", str(path), "-o", "tls/router.json5", "--clients", "tls"),
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (tmp_path / "tls").iterdir()) == sorted(
        f"{n}.json5" for n in ("router", "world", "s1", "r1", "r2", "operator", "observer")
    )
    control = json.loads(zenoh.Config.from_file(str(tmp_path / "tls/router.json5")).get_json("access_control"))
    assert control["enabled"] is True and control["default_permission"] == "deny"
    rules = {r["id"]: r for r in control["rules"]}
    puts = {r["id"]: r["key_exprs"] for r in control["rules"] if "put" in r["messages"] and r["flows"] == ["ingress"]}
    assert set(puts) == {"m:world:main:publish:ingress:put", "m:station:s1:publish:ingress:put",
                         "m:robot:r1:publish:ingress:put", "m:robot:r2:publish:ingress:put"}  # fmt: skip
    assert all(k.startswith("btfleet/m/robot/r1/") for k in puts["m:robot:r1:publish:ingress:put"])
    assert "btfleet/m/robot/r1/bid/*" in puts["m:robot:r1:publish:ingress:put"]
    assert rules["m:robot:r1:serve:ingress:declare_queryable"]["key_exprs"] == ["btfleet/m/robot/r1/bt_tree"]
    policies = {p["id"]: p for p in control["policies"]}
    assert policies["m:robot:r1"]["subjects"] == ["cn:r1"]
    subjects = {s["id"]: s for s in control["subjects"]}
    assert {k: v for k, v in subjects["cn:r1"].items() if v} == {"id": "cn:r1", "link_protocols": ["tls"],
                                                                  "cert_common_names": ["r1"]}  # fmt: skip
    client = zenoh.Config.from_file(str(tmp_path / "tls/r1.json5"))
    assert json.loads(client.get_json("transport/link/tls/connect_certificate")) == "deploy/certs/r1.pem"


def test_docs_security_shows_the_generated_permissions_table():
    text = (REPO / "docs" / "security.md").read_text()
    table = acl.permissions_table()
    assert table in text, "docs/security.md is out of date: paste `btfleet deploy table` into it"
    assert btfleet_out("deploy", "table") == table


def btfleet_out(*args: str) -> str:
    result = subprocess.run(btfleet_cmd(*args), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.mark.e2e
def test_a_fleet_over_mutual_tls_completes_its_tasks_through_the_generated_configuration(workdir, fleet):
    make_certs(workdir / "deploy" / "certs", ["world", "s1", "r1", "r2", "operator"])
    tls, local = f"tls/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    # Every member shows its own certificate: its client configuration names it (``btfleet up --acl``).
    members = {  # name: command, after, ready line (None: none), liveliness token
        "world": (f"btfleet world --map {HALL} --lockstep --dt 0.1 --expect 3", "router", "world ready", "world/main"),
        "s1": ("btfleet station --id s1 --pose 1,4,0 --docks 2 --db s1.db", "world", "station s1 ready", "station/s1"),
        "r1": ("btfleet robot --id r1 --spawn 5,2,0 --cid-db r1.cid.db", "s1", None, "robot/r1"),
        "r2": ("btfleet robot --id r2 --spawn 20,6,3.14 --cid-db r2.cid.db", "s1", None, "robot/r2"),
    }
    router = f"btfleet router --config tls/zenoh-router.json5 --listen {tls} --listen {local}"
    processes = {"router": {"command": router, "ready": ready("router ready")}}
    for name, (command, after, line, token) in members.items():
        env = {"BTFLEET_ZENOH_CONFIG": str(workdir / "tls" / f"{name}.json5")}
        processes[name] = {"command": command, "after": [after], "env": env, "alive": token}
        if line:
            processes[name]["ready"] = ready(line, timeout_s=60)
    path = write_fleet(
        workdir / "fleet.toml", fleet_toml(fleet, processes, env={"BTFLEET_CONNECT": tls}, connect=[local])
    )
    up = btfleet("up", str(path), "--acl", "tls", cwd=workdir, timeout=180)
    assert up.returncode == 0, up.stdout + up.stderr
    operator = ["--fleet", fleet, "--connect", tls]
    env = {"BTFLEET_ZENOH_CONFIG": str(workdir / "tls" / "operator.json5")}
    ids = []
    for start, goal in (("6,6", "9,6"), ("19,2", "15,2")):
        sub = btfleet("tasks", "submit", "--start", start, "--goal", goal, "--station", "s1", "--timeout", "10",
                      *operator, cwd=workdir, env=env)  # fmt: skip
        assert sub.returncode == 0, sub.stderr
        ids.append(sub.stdout.strip())
    deadline, records = time.monotonic() + 150, {}
    while time.monotonic() < deadline:
        listed = btfleet("tasks", "list", "--json", *operator, cwd=workdir, env=env)
        records = (
            {r["task"]["header"]["id"]: r for r in map(json.loads, listed.stdout.splitlines())}
            if listed.returncode == 0
            else {}
        )
        if all(records.get(i, {}).get("state") == "completed" for i in ids):
            break
        time.sleep(1.0)
    else:
        logs = "".join(btfleet("logs", n, "--run-dir", str(workdir / "runs" / fleet), "-n", "5", cwd=workdir).stdout
                       for n in ("router", "world", "s1", "r1", "r2"))  # fmt: skip
        pytest.fail(f"tasks not completed: { {i: records.get(i, {}).get('state') for i in ids} }\n{logs}")
    assert {records[i]["robot"] for i in ids} <= {"r1", "r2"}
    # Every process still runs under the identity it started with; `ps` watches over loopback TCP.
    state = ps_json(workdir / "runs" / fleet, workdir, liveliness=True)
    assert all(p["state"] == "running" for p in by_name(state).values()), state
    assert all(by_name(state)[n]["liveliness"] for n in ("world", "s1", "r1", "r2")), state
    # A robot may not submit tasks: with r1's certificate the station never answers.
    env_r1 = {"BTFLEET_ZENOH_CONFIG": str(workdir / "tls" / "r1.json5")}
    sub = btfleet("tasks", "submit", "--start", "6,6", "--goal", "9,6", "--station", "s1", "--timeout", "1",
                  *operator, cwd=workdir, env=env_r1)  # fmt: skip
    assert sub.returncode != 0 and "did not answer" in sub.stderr, sub.stdout + sub.stderr
    down = btfleet("down", "--run-dir", str(workdir / "runs" / fleet), cwd=workdir, timeout=60)
    assert down.returncode == 0, down.stderr


@pytest.mark.e2e
def test_the_two_host_tls_example_holds_each_host_to_its_members(workdir, fleet):
    """deploy/two-host-tls-{a,b}.toml on one machine, each "host" in its own directory with its own router
    certificate: a robot on host B reaches an observer on host A as itself, and nothing it forges does."""
    host_a, host_b = workdir / "a", workdir / "b"
    make_certs(host_a / "deploy/certs", ["world", "s1", "s2", "observer"])
    (host_b / "deploy/certs").mkdir(parents=True)
    for name in ("ca.pem", "ca-key.pem"):
        shutil.copy(host_a / "deploy/certs" / name, host_b / "deploy/certs" / name)
    make_certs(host_b / "deploy/certs", ["r1", "r2", "r3"], router_cn="router-b")  # signed by host A's CA
    ports = {n: str(free_port()) for n in ("BTFLEET_LOCAL_A", "BTFLEET_PORT_A", "BTFLEET_LOCAL_B", "BTFLEET_PORT_B")}
    env = {"BTFLEET_FLEET": fleet, **ports}
    for host, part in ((host_b, "b"), (host_a, "a")):
        up = btfleet("up", str(REPO / f"deploy/two-host-tls-{part}.toml"), "--only", "router", "--acl", "deploy/tls",
                     cwd=host, env=env, timeout=90)  # fmt: skip
        assert up.returncode == 0, up.stdout + up.stderr
    assert sorted(p.name for p in (host_b / "deploy/tls").glob("*.json5")) == [
        "observer.json5", "operator.json5", "r1.json5", "r2.json5", "r3.json5", "zenoh-router.json5"]  # fmt: skip
    observer = tls_node(host_a / "deploy/tls", "observer", f"tls/127.0.0.1:{ports['BTFLEET_PORT_A']}", fleet,
                        "client", "o1", cwd=host_a)  # fmt: skip
    r1 = tls_node(host_b / "deploy/tls", "r1", f"tls/127.0.0.1:{ports['BTFLEET_PORT_B']}", fleet, "robot", "r1",
                  cwd=host_b)  # fmt: skip
    heard: list[tuple[str, bytes]] = []
    sub = observer.session.declare_subscriber(
        f"btfleet/{fleet}/**", lambda s: heard.append((str(s.key_expr), s.payload.to_bytes()))
    )
    k = r1.keys
    forged = [k.key(keys.CMD_VEL, "r2"), k.key(keys.CLOCK, keys.WORLD_ID), k.key(keys.AWARD, "s1", "r1", "station")]
    try:

        def crossed():
            r1.session.put(k.key(keys.CMD_VEL, "r1"), b"own")
            for key in forged:
                r1.session.put(key, b"forged")
            return any(p == b"own" for _, p in heard)

        wait_for(crossed, timeout=20, interval=0.2, what="r1's own command to cross from host B to host A")
        time.sleep(0.5)
        assert [key for key, p in heard if p == b"forged"] == []
    finally:
        sub.undeclare()
        r1.close()
        observer.close()
    for host, part in ((host_a, "a"), (host_b, "b")):
        down = btfleet("down", "--run-dir", str(host / "runs" / f"{fleet}-{part}"), cwd=host)
        assert down.returncode == 0, down.stderr
