"""The ``btfleet`` command: help, version, schema export and contract check, and the router."""

from __future__ import annotations

import json
import subprocess

from typer.testing import CliRunner

from cli import app
from protocol.transport import Envelope, Node, TransportSettings
from tests.conftest import btfleet_cmd, free_port, read_line_with, wait_for

runner = CliRunner()


def test_help_lists_groups():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for group in ("protocol", "router", "version"):
        assert group in result.output


def test_schema_export_and_check(tmp_path):
    result = runner.invoke(app, ["protocol", "schema", "--out", str(tmp_path)])
    assert result.exit_code == 0 and "wrote" in result.output
    assert json.loads((tmp_path / "Task.json").read_text())["$ref"] == "#/$defs/Task"
    result = runner.invoke(app, ["protocol", "check"])
    assert result.exit_code == 0, result.output


def test_router_process_carries_messages_and_stops_on_sigterm(spawn, fleet):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = spawn(btfleet_cmd("router", "--listen", endpoint, "--log-json"))
    read_line_with(router, "router ready")
    spy = spawn(btfleet_cmd("protocol", "spy", "--fleet", fleet, "--connect", endpoint, "--count", "1"))
    from protocol import keys
    from protocol.messages import StepDone

    node = Node(TransportSettings(connect=[endpoint]), fleet, "robot", "r1")
    try:

        def spied():
            node.publish(keys.STEP_DONE, StepDone(participant="r1", step=4))
            return spy.poll() is not None

        wait_for(spied, timeout=10, interval=0.1, what="spy to print one message")
        line = json.loads(spy.stdout.readline())
        assert line["type"] == "StepDone" and line["msg"]["step"] == 4
        assert line["key"] == f"btfleet/{fleet}/robot/r1/step_done"
    finally:
        node.close()
    router.terminate()
    assert router.wait(5) == 0
    log = router.stderr.read()
    assert '"process": "router"' in log and "stopped" in log


def test_bad_mode_is_a_clear_error(fleet):
    proc = subprocess.run(
        btfleet_cmd("protocol", "spy", "--fleet", fleet, "--mode", "broker", "--count", "1"),
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode != 0 and "unknown Zenoh mode 'broker'" in proc.stderr
    _ = Envelope
