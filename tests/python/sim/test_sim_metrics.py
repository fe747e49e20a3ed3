# SPDX-License-Identifier: MIT
"""Run metrics and path comparison on hand-made traces with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swipenav_sim.compare import compare_traces
from swipenav_sim.metrics import compute_metrics, distance_to_obstacle, polyline_distance
from swipenav_sim.scenario import Obstacle
from swipenav_sim.trace import COL, COLUMNS, Trace, read_trace, write_trace


def make_trace(xs, ys, states=None, dt: float = 0.1) -> Trace:
    n = len(xs)
    data = np.zeros((n, len(COLUMNS)))
    data[:, COL["t_s"]] = np.arange(n) * dt
    data[:, COL["x_true_m"]] = xs
    data[:, COL["y_true_m"]] = ys
    data[:, COL["state"]] = states if states is not None else np.ones(n)
    return Trace(data)


def test_path_length_of_a_right_angle_is_the_sum_of_its_legs() -> None:
    tr = make_trace([0, 1, 2, 2, 2], [0, 0, 0, 1.5, 3])
    m = compute_metrics(tr, [], (2, 3))
    assert m.path_length_m == pytest.approx(5.0)
    assert m.final_error_m == pytest.approx(0.0)
    assert m.min_clearance_m is None


def test_time_to_goal_is_the_first_row_in_state_goal_reached() -> None:
    tr = make_trace([0, 1, 2, 3, 3], [0, 0, 0, 0, 0], states=[1, 1, 1, 2, 2])
    m = compute_metrics(tr, [], (3.0, 0.0))
    assert m.reached_goal and m.time_to_goal_s == pytest.approx(0.3)
    tr2 = make_trace([0, 1], [0, 0], states=[1, 3])
    m2 = compute_metrics(tr2, [], (3.0, 4.0))
    assert not m2.reached_goal and m2.time_to_goal_s is None
    assert m2.final_error_m == pytest.approx(math.hypot(2, 4))


def test_clearance_to_box_and_circle_surfaces() -> None:
    box = Obstacle("box", 2.5, 0.1, 0.25, 0.25)
    circle = Obstacle("circle", 0.0, 2.0, 0.5, 0.0)
    # passes under the box at y = -0.4: 0.25 m below its bottom face (y = -0.15)
    tr = make_trace(np.linspace(0, 5, 51), np.full(51, -0.4))
    assert compute_metrics(tr, [box], (5, -0.4)).min_clearance_m == pytest.approx(0.25)
    # nearest to the corner (2.75, -0.15) from (3.05, -0.55): 0.3, 0.4 -> 0.5
    tr = make_trace([3.05], [-0.55])
    assert compute_metrics(tr, [box], (0, 0)).min_clearance_m == pytest.approx(0.5)
    assert compute_metrics(tr, [box, circle], (0, 0)).min_clearance_m == pytest.approx(0.5)
    # circle: centre distance minus radius, and 0 inside
    assert float(distance_to_obstacle(circle, np.array([0.0]), np.array([0.0]))[0]) == pytest.approx(1.5)
    assert float(distance_to_obstacle(circle, np.array([0.1]), np.array([2.1]))[0]) == 0.0
    assert float(distance_to_obstacle(box, np.array([2.5]), np.array([0.1]))[0]) == 0.0


def test_robot_radius_is_subtracted_from_the_clearance() -> None:
    box = Obstacle("box", 0.0, 0.0, 0.5, 0.5)
    tr = make_trace([1.0], [0.0])
    assert compute_metrics(tr, [box], (0, 0), robot_radius_m=0.2).min_clearance_m == pytest.approx(0.3)


def test_polyline_distance_uses_segments_not_only_vertices() -> None:
    lx, ly = np.array([0.0, 10.0]), np.array([0.0, 0.0])
    d = polyline_distance(np.array([5.0, -3.0, 12.0]), np.array([0.02, 4.0, 0.0]), lx, ly)
    assert d == pytest.approx([0.02, 5.0, 2.0])


def test_compare_traces_reports_lateral_offset_and_length_difference() -> None:
    xs = np.linspace(0, 4, 81)
    a = make_trace(xs, 0.005 * np.sin(xs * 3))
    b = make_trace(xs, np.zeros_like(xs))
    c = compare_traces(a, b)
    assert c.max_deviation_m == pytest.approx(0.005, rel=0.02)
    assert c.path_length_b_m == pytest.approx(4.0)
    assert 0 < c.path_length_rel_diff < 1e-3
    far = compare_traces(make_trace(xs, np.full_like(xs, 0.3)), b)
    assert far.max_deviation_m == pytest.approx(0.3)


def test_trace_csv_round_trip_keeps_values_and_state(tmp_path) -> None:
    tr = make_trace([0, 1.23456789, 2], [0, -0.5, 1e-7], states=[0, 1, 2])
    p = tmp_path / "t.csv"
    write_trace(tr, p)
    back = read_trace(p)
    assert p.read_text().splitlines()[0] == ",".join(COLUMNS)
    np.testing.assert_allclose(back.data, tr.data, rtol=1e-8, atol=1e-12)


def test_trace_csv_keeps_the_fractional_clearance_target(tmp_path) -> None:
    tr = make_trace([0, 1, 2], [0, 0, 0], states=[0, 1, 2])
    tr.data[:, COL["clearance_target_m"]] = 0.1
    tr.data[:, COL["nav_state"]] = 3
    p = tmp_path / "t.csv"
    write_trace(tr, p)
    back = read_trace(p)
    np.testing.assert_allclose(back.data[:, COL["clearance_target_m"]], 0.1)
    assert p.read_text().splitlines()[1].split(",")[COL["nav_state"]] == "3"
