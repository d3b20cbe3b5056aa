"""``btfleet run --dashboard`` starts a live dashboard with the run, on loopback; once the run is over it goes on
serving the final state (until Ctrl-C, or ``--dashboard-linger S``), then stops with the router."""

from __future__ import annotations

import re
import time
import urllib.request
from pathlib import Path

import pytest

from tests.fleet.launch.runhelpers import children_of_run, start_btfleet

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


def test_run_serves_a_dashboard_while_it_runs_and_the_final_state_after(tmp_path: Path):
    scenario = tmp_path / "dash.toml"
    scenario.write_text(SCENARIO)
    log = tmp_path / "run.log"
    proc = start_btfleet(str(scenario), "--results", str(tmp_path / "out"), "--dashboard", "--dashboard-port", "0",
                         "--dashboard-linger", "4", cwd=tmp_path, log=log)  # fmt: skip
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
        serving = f"dashboard: serving the final state at {url} for 4 s"
        deadline = time.monotonic() + 120
        while serving not in log.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        t_serving = time.monotonic()
        text = log.read_text()
        assert serving in text and "1/1 completed" in text and "results in" in text, text[-3000:]
        state = urllib.request.urlopen(url + "api/state", timeout=10).read().decode()
        assert '"completed"' in state  # the run is over and its final state is still served
        assert proc.wait(60) == 0, log.read_text()[-3000:]
        assert time.monotonic() - t_serving >= 3.0  # it stayed for its 4 s
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert "dashboard: stopped" in text and "router: stopped" in text, text[-2000:]
    assert text.index("results in") < text.index("dashboard: stopping")
    assert children_of_run(proc.pid) == []
