"""Helpers for the access-control tests: test certificates, a generated router configuration, a real TLS router.

Certificates come from ``deploy/certs/make-test-certs.sh`` (one per identity, common name = id), the
router configuration and each identity's client configuration from ``btfleet deploy acl``, and the
router is ``btfleet router --config`` as a separate process.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from protocol.transport import Node, TransportSettings
from tests.conftest import REPO, btfleet_cmd, free_port, read_line_with

CERTS_SCRIPT = REPO / "deploy" / "certs" / "make-test-certs.sh"


def make_certs(directory: Path, names: list[str], router_cn: str = "router-a") -> Path:
    """A CA (unless ``directory`` has one), a router certificate and one certificate per name (CN = name)."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    env = {**os.environ, "ROUTER_CN": router_cn}
    cmd = ["bash", str(CERTS_SCRIPT), str(directory), *names]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True, env=env)
    return directory


def fleet_file(path: Path, fleet: str, robots: list[str], stations: list[str], extra: str = "") -> Path:
    """A fleet file with a world, stations and robots (only its members matter to ``deploy acl``)."""
    text = f'name = "{fleet}"\n[process.world]\ncommand = "btfleet world"\n'
    for s in stations:
        text += f'[process.{s}]\ncommand = "btfleet station --id {s} --pose 1,1"\n'
    text += f'[process.robot]\ninstances = {robots!r}\ncommand = "btfleet robot --id {{instance}}"\n'.replace("'", '"')
    path.write_text(text + extra)
    return path


def generate(fleet_toml: Path, out_dir: Path, certs: Path, *extra: str) -> subprocess.CompletedProcess:
    """``btfleet deploy acl``: the router's configuration and every identity's client configuration."""
    cmd = btfleet_cmd("deploy", "acl", str(fleet_toml), "-o", str(out_dir / "zenoh-router.json5"),
                      "--certs", str(certs), "--clients", str(out_dir), *extra)  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=out_dir)
    assert result.returncode == 0, result.stderr
    return result


class Router:
    """``btfleet router --config`` on a free TLS port and a free loopback TCP port."""

    def __init__(self, config: Path) -> None:
        self.tls, self.tcp = f"tls/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
        cmd = btfleet_cmd("router", "--config", str(config), "--listen", self.tls, "--listen", self.tcp)
        self.log = open(config.parent / "router.log", "w+")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, env={**os.environ, "PYTHONUNBUFFERED": "1"}, stdout=subprocess.PIPE,
                                     stderr=self.log, text=True)  # fmt: skip
        self.proc.stderr = open(self.log.name)  # noqa: SIM115 - read_line_with reads it on failure
        read_line_with(self.proc, "router ready", timeout=30)

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stderr.close()
        self.log.close()


def tls_node(clients: Path, cn: str, endpoint: str, fleet: str, role: str, id_: str, cwd: Path | None = None) -> Node:
    """A Node that joins over mutual TLS with the certificate of ``cn`` (its generated client configuration).

    Relative certificate paths in that configuration count from ``cwd`` (Zenoh reads them on opening)."""
    settings = TransportSettings(connect=[endpoint], config_file=str(clients / f"{cn}.json5"))
    with contextlib.chdir(cwd or Path.cwd()):
        return Node(settings, fleet, role, id_)
