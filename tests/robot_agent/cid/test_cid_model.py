"""CID network: synthetic data, torch training that learns, numpy inference equal to torch, packaged weights."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from robot_agent.cid import model as cid_model
from robot_agent.cid import synthetic
from robot_agent.cid.features import accuracy
from robot_agent.cid.inference import CIDModel, packaged
from tests.conftest import REPO


def test_synthetic_data_follows_the_seed():
    a, b = synthetic.generate(2000, seed=5), synthetic.generate(2000, seed=5)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert not np.array_equal(a.x, synthetic.generate(2000, seed=6).x)
    d, np_, batt, v = a.x.T
    assert (np_ == 1).all() and (batt >= 10).all() and (batt <= 100).all() and (v >= 0.1).all() and (v <= 0.5).all()
    assert d.max() <= 100 * np.sqrt(2)
    assert np.allclose(a.y[:, 0], d / v / 60) and np.allclose(a.y[:, 1], 5 * a.y[:, 0])  # 5 % per minute
    train, test = a.split(0.8, seed=0)
    assert (len(train), len(test)) == (1600, 400)


@pytest.mark.parametrize("arch", ["default", "paper"])
def test_numpy_inference_equals_torch_forward(arch):
    data = synthetic.generate(400, seed=1)
    train, test = data.split(0.8, 1)
    trained, _ = cid_model.fit(train, test, arch=arch, seed=3, max_epochs=2, target_accuracy=None)
    net = cid_model.to_torch(trained)
    x = np.concatenate([data.x, np.array([[0.0, 1, 50, 0.3], [5.0, 7, 12, 0.1], [120.0, 3, 99, 0.5]])])
    ours = trained.predict_batch(x)
    theirs = cid_model.torch_forward(net, trained, x)
    assert np.allclose(ours, theirs, rtol=1e-5, atol=1e-5)
    # And through the file format.
    again = CIDModel.from_bytes(trained.to_bytes())
    assert np.array_equal(again.predict_batch(x), ours)


def test_training_reduces_error_and_reaches_the_seed_accuracy():
    train, test = synthetic.generate(2500, seed=2).split(0.8, 2)
    logs = []
    trained, history = cid_model.fit(train, test, arch="default", seed=0, max_epochs=40, on_epoch=logs.append)
    assert history == logs and len(history) >= 2
    assert history[-1].loss < history[0].loss
    assert history[-1].test_accuracy >= 0.96
    fresh = cid_model.export(cid_model.build("default"), "default", cid_model._norms(train, cid_model.SPECS["default"]))
    mae_before = np.abs(fresh.predict_batch(test.x) - test.y).mean()
    mae_after = np.abs(trained.predict_batch(test.x) - test.y).mean()
    assert mae_after < 0.1 * mae_before


def test_training_is_reproducible():
    train, test = synthetic.generate(300, seed=4).split(0.8, 4)
    a, _ = cid_model.fit(train, test, arch="default", seed=7, max_epochs=3, target_accuracy=None)
    b, _ = cid_model.fit(train, test, arch="default", seed=7, max_epochs=3, target_accuracy=None)
    assert a.to_bytes() == b.to_bytes()


def test_packaged_weights():
    test = synthetic.generate(2000, seed=1234)
    default = packaged("default")
    assert default.layout == "4-32-32-2" and default.activation == "tanh"
    assert accuracy(default.predict_batch(test.x), test.y) >= 0.96
    paper = packaged("paper")
    assert paper.layout == "4-20-20-2" and paper.activation == "linear"
    # A stack of linear layers is one affine map: it cannot fit dT = d / (60 V) to 5 %.
    assert accuracy(paper.predict_batch(test.x), test.y) < 0.5
    with pytest.raises(ValueError, match="unknown CID architecture"):
        packaged("huge")


def test_train_synthetic_command(tmp_path):
    out = tmp_path / "w.npz"
    cmd = [sys.executable, str(REPO / "cli.py"), "cid", "train-synthetic", "--rows", "1500", "--max-epochs", "30"]
    proc = subprocess.run([*cmd, "--out", str(out), "--seed", "1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("epoch    1  loss ") and "test_acc" in lines[0]
    summary = json.loads(lines[-1])
    assert summary["reached_target"] and summary["test_accuracy"] >= 0.96 and summary["layout"] == "4-32-32-2"
    assert CIDModel.load(out).arch == "default"
    bad = subprocess.run([*cmd, "--arch", "huge"], capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "unknown architecture" in bad.stderr


def test_robot_side_modules_do_not_import_torch():
    code = (
        "import sys; import robot_agent.cid.inference, robot_agent.cid.bidding, robot_agent.cid.store, "
        "robot_agent.cid.trainer, robot_agent.planning; "
        "m = robot_agent.cid.inference.packaged('default'); m.predict(10, 1, 50, 0.3); "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
