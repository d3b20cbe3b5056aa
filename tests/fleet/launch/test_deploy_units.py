"""The systemd unit templates in ``deploy/systemd`` are valid units that run the right btfleet command."""

from __future__ import annotations

import configparser
import shutil
import subprocess

import pytest

from tests.conftest import REPO

UNITS = REPO / "deploy" / "systemd"
EXPECTED = {
    "btfleet-router.service": "router --config deploy/zenoh-router.json5",
    "btfleet-world.service": "world --map ${BTFLEET_MAP}",
    "btfleet-station@.service": "station --id %i",
    "btfleet-robot@.service": "robot --id %i",
}


def _unit(name: str) -> configparser.ConfigParser:
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str  # systemd keys are case-sensitive
    parser.read(UNITS / name)
    return parser


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_unit_runs_its_command_and_stops_its_whole_cgroup(name):
    unit = _unit(name)
    assert {"Unit", "Service", "Install"} <= set(unit.sections())
    service = unit["Service"]
    assert service["ExecStart"].startswith("/opt/btfleet/.venv/bin/btfleet ")
    assert EXPECTED[name] in service["ExecStart"]
    assert service["Restart"] == "on-failure" and service["KillMode"] == "control-group"
    assert "EnvironmentFile=-/etc/btfleet/fleet.env" in (UNITS / name).read_text()
    if name != "btfleet-router.service":
        assert "btfleet-router.service" in unit["Unit"]["After"]


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_systemd_accepts_the_units(tmp_path):
    paths = []
    for name in EXPECTED:
        # Instantiate the templates and point ExecStart at a program that exists here.
        target = tmp_path / name.replace("@.", "@x1.")
        target.write_text((UNITS / name).read_text().replace("/opt/btfleet/.venv/bin/btfleet", "/bin/true"))
        paths.append(str(target))
    result = subprocess.run(
        ["systemd-analyze", "verify", "--man=no", *paths], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0 and result.stderr.strip() == "", result.stderr
