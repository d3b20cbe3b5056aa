"""Every benchmark runs in ``--smoke`` mode, so none can rot: a bench that breaks fails the suite.

Smoke runs measure nothing worth quoting (they are seconds, not minutes); they prove that each script
still starts, drives the real components it measures, and prints its figures as a last JSON line.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.conftest import REPO

BENCHES = sorted((REPO / "bench").glob("*.py"))


def test_there_are_benchmarks():
    assert len(BENCHES) >= 10


@pytest.mark.parametrize("bench", BENCHES, ids=lambda p: p.stem)
def test_bench_smoke(bench):
    out = subprocess.run([sys.executable, str(bench), "--smoke"], capture_output=True, text=True, timeout=280, cwd=REPO)
    assert out.returncode == 0, f"{bench.name} --smoke failed:\n{out.stdout[-2000:]}\n{out.stderr[-3000:]}"
    last = [line for line in out.stdout.splitlines() if line.strip()][-1]
    figures = json.loads(last)
    assert isinstance(figures, dict) and figures, f"{bench.name}: the last line is not a JSON object of figures"
