"""``btfleet run --dashboard`` starts a live dashboard with the run, on loopback, and stops it with the run."""

from __future__ import annotations

import re
import time
import urllib.request
from pathlib import Path

import pytest

from tests.fleet.launch.runhelpers import start_btfleet

pytestmark = pytest.mark.e2e

SCENARIO = """
name = "dash"
seed = 3
robots = 1
stations = 1
[[task]]
start = [8, 6]
goal = [12, 10]
"""


def test_run_serves_a_dashboard_while_it_runs(tmp_path: Path):
    scenario = tmp_path / "dash.toml"
    scenario.write_text(SCENARIO)
    log = tmp_path / "run.log"
    proc = start_btfleet(str(scenario), "--results", str(tmp_path / "out"), "--dashboard", "--dashboard-port", "0",
                         cwd=tmp_path, log=log)  # fmt: skip
    try:
        url = None
        deadline = time.monotonic() + 90
        while url is None and time.monotonic() < deadline and proc.poll() is None:
            found = re.search(r"dashboard: (http://127\.0\.0\.1:\d+/)", log.read_text())
            url = found.group(1) if found else None
            time.sleep(0.1)
        assert url, f"no dashboard line in the run's output:\n{log.read_text()[-3000:]}"
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "btfleet" in page and "<script" in page
        assert proc.wait(120) == 0, log.read_text()[-3000:]
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert "dashboard: stopped" in text or "dashboard: stopping" in text, text[-2000:]
    assert "1/1 completed" in text
