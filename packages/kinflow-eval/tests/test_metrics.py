"""Metrics on hand-computed examples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kinflow.eval import GraspResults, collision_rate, njd, success_rate, table_markdown
from kinflow.eval._schedule import vocabulary


def test_success_rate_and_bootstrap_interval():
    r = success_rate([1, 1, 1, 0])
    assert r.rate == 0.75 and r.n == 4 and 0.0 <= r.low <= 0.75 <= r.high <= 1.0
    big = success_rate(np.arange(1000) < 800)
    # binomial standard error sqrt(0.8 * 0.2 / 1000) = 0.0126: the 95 % interval is about +-0.025
    assert big.rate == 0.8 and big.low == pytest.approx(0.775, abs=0.006) and big.high == pytest.approx(0.825, abs=0.006)
    assert success_rate([True] * 10).low == 1.0
    assert math.isnan(success_rate([]).rate)
    # cluster bootstrap: two scenes, one all held and one all dropped -> the interval spans both
    g = success_rate([1, 1, 0, 0], groups=["a", "a", "b", "b"])
    assert g.rate == 0.5 and g.low == 0.0 and g.high == 1.0
    assert success_rate([1, 0], seed=3) == success_rate([1, 0], seed=3)


def test_collision_rate():
    r = GraspResults("collision", "x", [0, 1, 1, 0], [0, 1, 2, 0], vocabulary("collision"))
    assert collision_rate(r).rate == 0.5


def test_njd_hand_computed():
    lo, hi = np.array([0.0, -1.0]), np.array([2.0, 1.0])
    q = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.5]])
    # normalised: dof0 -> [-1, 1, 0] (std sqrt(2/3)); dof1 -> [0, 0, 0.5] (std sqrt(2)/6)
    expected = (math.sqrt(2 / 3) + math.sqrt(2) / 6) / 2
    assert njd(q, lo, hi) == pytest.approx(expected)
    # only the first two count: dof0 [-1, 1] (std 1), dof1 [0, 0] (std 0)
    assert njd(q, lo, hi, success=[True, True, False]) == pytest.approx(0.5)
    assert math.isnan(njd(np.zeros((5, 0)), [], []))  # 0-DoF gripper: undefined
    assert math.isnan(njd(q, lo, hi, success=[True, False, False]))  # one grasp: no spread to measure


def test_table_markdown_is_table_one_format():
    rows = {"kinflow": {"franka": (0.979, 0.247), "dummy": (0.5, float("nan"))}, "reference": {"franka": (0.981, 0.25)}}
    md = table_markdown(rows, grippers=["franka", "dummy"])
    assert md.splitlines() == [
        "| success % / NJD | franka | dummy |",
        "|---|---:|---:|",
        "| kinflow | 97.9 / 0.247 | 50.0 / – |",
        "| reference | 98.1 / 0.250 |  |",
    ]
