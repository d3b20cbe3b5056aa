"""`btfleet experiment paper --quick` end to end: real fleets, real training, real baselines."""

from __future__ import annotations

import csv
import json
import math
import subprocess

import pytest

from tests.conftest import btfleet_cmd

FIGURES = [
    "fig29_training_synthetic.png",
    "fig30_training_simulation.png",
    "fig31_time_error_synthetic.png",
    "fig32_battery_error_synthetic.png",
    "fig33_time_error_learned.png",
    "fig34_battery_error_learned.png",
    "fig35_time_abs_error.png",
    "fig36_battery_abs_error.png",
    "fig37_total_time_synthetic.png",
    "fig38_total_distance_synthetic.png",
    "fig39_total_time_learned.png",
    "fig40_total_distance_learned.png",
    "allocation_ratios.png",
]


def _csv(path):
    with path.open() as f:
        return list(csv.DictReader(f))


@pytest.mark.timeout(400)
def test_quick_experiment(tmp_path):
    out = tmp_path / "exp"
    proc = subprocess.run(
        btfleet_cmd("experiment", "paper", "--quick", "--out", str(out)), capture_output=True, text=True, timeout=380
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for f in FIGURES:
        png = out / "figures" / f
        assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG", f
    head = json.loads((out / "headline.json").read_text())
    runs = _csv(out / "runs.csv")
    assert {r["config"] for r in runs} == {"synthetic", "learned", "paper"}
    assert len(runs) == 12 and sum(int(r["tasks"]) for r in runs) == head["tasks_total"] == 3 * (1 + 2 + 2 + 4)
    # btfleet's own configurations finish every task; the seed's paper arch may lose some (reported, not hidden)
    assert all(r["completed"] == r["tasks"] for r in runs if r["config"] != "paper")
    preds = _csv(out / "predictions.csv")
    assert preds and all(math.isfinite(float(p[k])) for p in preds for k in ("dT_error_min", "dB_error_pct"))
    syn, lrn = head["mae"]["synthetic"], head["mae"]["learned"]
    # errors in relative terms: time and battery summed as fractions of the synthetic error
    assert lrn["dB_pct"] < syn["dB_pct"]
    assert lrn["dT_min"] / syn["dT_min"] + lrn["dB_pct"] / syn["dB_pct"] < 2
    alloc = _csv(out / "allocation.csv")
    methods = {r["method"] for r in alloc}
    assert {"(a) optimal", "(b) greedy", "(c) paper synthetic", "(d) default learned"} <= methods
    for r in alloc:
        # a run that lost tasks has no ratio (nan); nothing else beats the optimum on its own model
        if r["source"] == "path model" and r["method"] != "(a) optimal makespan" and r["distance_ratio"] != "nan":
            assert float(r["distance_ratio"]) >= 1 - 1e-6, r
    curves = _csv(out / "training_curves.csv")
    assert {c["curve"] for c in curves} == {"synthetic/default", "synthetic/paper", "simulation/default"}
    assert "Allocation quality" in (out / "report.md").read_text()
