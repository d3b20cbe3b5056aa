"""CID store: smart replace, capping, new-row tracking, bad input and persistence of weights."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from robot_agent.cid.inference import packaged
from robot_agent.cid.store import CIDStore, Row
from robot_agent.cid.trainer import load_model


def row(xi=0.0, yi=0.0, xf=10.0, yf=0.0, dt=1.0, **kw) -> Row:
    return Row(
        xI=xi, yI=yi, xF=xf, yF=yf, np=kw.pop("np", 1), d=kw.pop("d", 10.0), B=80.0, V=0.3, dT=dt, dB=5 * dt, **kw
    )


def test_smart_replace_within_tolerance(tmp_path):
    s = CIDStore(tmp_path / "r1.db", tolerance=0.5)
    assert s.add(row(dt=1.0)) == "appended"
    assert s.add(row(xi=0.3, yi=-0.3, xf=10.2, dt=2.0)) == "replaced"  # both ends within 0.5 m
    assert s.count() == 1 and s.rows()[0].dT == 2.0 and s.rows()[0].xI == 0.3
    assert s.add(row(xi=0.3, yi=0.3, xf=10.0, yf=0.6, dt=3.0)) == "appended"  # goal 0.6 m away
    assert s.add(row(xi=5.0, xf=10.0, dt=4.0)) == "appended"  # same goal, other start
    assert s.count() == 3


def test_replace_picks_the_nearest_row(tmp_path):
    s = CIDStore(tmp_path / "r1.db", tolerance=1.0)
    s.add(row(xi=0.0, dt=1.0))
    s.add(row(xi=1.5, dt=2.0))  # 1.5 m from the first: appended
    s.add(row(xi=1.2, dt=9.0))  # within 1 m of both; nearer the second
    assert sorted(r.dT for r in s.rows()) == [1.0, 9.0]


def test_cap_drops_the_oldest_and_replacement_counts_as_newest(tmp_path):
    s = CIDStore(tmp_path / "r1.db", max_rows=3)
    for i in range(3):
        s.add(row(xi=10.0 * i, dt=float(i)))
    s.add(row(xi=0.1, dt=7.0))  # replaces the oldest (xi=0): it is now the newest
    s.add(row(xi=100.0, dt=8.0))  # cap: the oldest now is xi=10
    assert [r.dT for r in s.rows()] == [2.0, 7.0, 8.0]
    for i in range(10):
        s.add(row(xi=200.0 + 10 * i, dt=100.0 + i))
    assert s.count() == 3 and [r.dT for r in s.rows()] == [107.0, 108.0, 109.0]


def test_new_rows_since_training(tmp_path):
    s = CIDStore(tmp_path / "r1.db")
    for i in range(4):
        s.add(row(xi=10.0 * i))
    assert s.new_fraction() == 1.0
    ids, x, y = s.snapshot()
    assert x.shape == (4, 4) and y.shape == (4, 2) and x[0].tolist() == [10.0, 1.0, 80.0, 0.3]
    s.add(row(xi=99.0))  # written while a training runs
    s.mark_trained(ids)
    assert s.new_count() == 1 and s.new_fraction() == pytest.approx(0.2)
    s.add(row(xi=0.1))  # a replaced row is new again
    assert s.new_count() == 2


def test_rows_keep_all_fields(tmp_path):
    s = CIDStore(tmp_path / "r1.db")
    r = Row(
        xI=1.5, yI=-2, xF=3, yF=4, np=3, d=7.5, B=55, V=0.25, dT=1.25, dB=6.5,
        kind="virtual", outcome="aborted", t=12.5, TR=("gripper", "lift"),
    )  # fmt: skip
    s.add(r)
    assert s.rows() == [r]


def test_bad_rows_and_files_are_refused_with_a_reason(tmp_path):
    with pytest.raises(ValueError, match="kind"):
        row(kind="dream")
    with pytest.raises(ValueError, match="outcome"):
        row(outcome="lost")
    with pytest.raises(ValueError, match="dT must be finite"):
        row(dt=float("nan"))
    bogus = tmp_path / "not.db"
    bogus.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(ValueError, match="not a CID database"):
        CIDStore(bogus)


def test_weights_persist_across_restart(tmp_path):
    path = tmp_path / "r1.db"
    s = CIDStore(path)
    assert load_model(s, "default").to_bytes() == packaged("default").to_bytes()  # nothing learned yet
    m = packaged("default")
    # A "learned" model: the packaged one with a shifted output bias.
    learned = type(m)(
        m.arch, m.activation, m.transform, m.weights, (*m.biases[:-1], m.biases[-1] + 0.5), m.x_mean, m.x_std,
        m.y_mean, m.y_std, {"note": "learned"},
    )  # fmt: skip
    s.add(row())
    s.save_weights("default", learned.to_bytes(), rows_used=1)
    s.close()
    again = CIDStore(path)
    got = load_model(again, "default")
    x = np.array([[12.0, 2, 70, 0.3], [40.0, 5, 30, 0.2]])
    assert np.array_equal(got.predict_batch(x), learned.predict_batch(x))
    assert not np.allclose(got.predict_batch(x), m.predict_batch(x))
    assert load_model(again, "paper").arch == "paper"  # another arch: the packaged one
    assert again.count() == 1
    # Corrupt weights fall back to the packaged model instead of crashing the robot.
    again.db.execute("UPDATE cid_model SET weights = ?", (sqlite3.Binary(b"junk"),))
    assert load_model(again, "default").to_bytes() == m.to_bytes()
