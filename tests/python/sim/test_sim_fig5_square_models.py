# SPDX-License-Identifier: MIT
"""The two ways the Figure 5 square can sit in the robot's obstacle table
(README, "Figure 5"): as a box, the nearest-point distance of eq. (9) makes
the flat face push only along -x, so on the start line there is a local
minimum of P where w_g/d_g^2 = w_o/d_o^2 and the constant-speed robot (eq. 16)
loops there before it escapes; as the circle through the square's corners the
robot turns away smoothly. Both reach the goal without touching the square."""

from __future__ import annotations

import math

import numpy as np

from swipenav_sim.metrics import compute_metrics
from swipenav_sim.scenario import final_goal, obstacle_intervals

W_G, W_O = 40.0, 1.0
FACE_X, GOAL_X = 2.25, 5.0


def _local_minimum_x() -> float:
    # On y = 0 the box face is d_o = FACE_X - x away, the goal d_g = GOAL_X - x:
    # w_g / d_g^2 = w_o / d_o^2  <=>  GOAL_X - x = sqrt(w_g / w_o) (FACE_X - x)
    k = math.sqrt(W_G / W_O)
    return (k * FACE_X - GOAL_X) / (k - 1.0)


def _turned_rad(theta: np.ndarray) -> float:
    return float(np.sum(np.abs(np.diff(np.unwrap(theta)))))


def test_square_as_box_loops_at_the_local_minimum_then_reaches_the_goal(golden) -> None:
    sc, sil, _ = golden("fig5_box_constant")
    m = compute_metrics(sil.trace, obstacle_intervals(sc), final_goal(sc))
    assert m.reached_goal and m.min_clearance_m > 0.0
    x, theta = sil.trace.col("x_true_m"), sil.trace.col("theta_true_rad")
    x_min = _local_minimum_x()
    assert abs(x_min - 1.735) < 0.01
    near = np.abs(x - x_min) < 0.3
    # the robot spends seconds near the minimum and turns more than a full circle there
    t = sil.trace.col("t_s")
    dt = float(t[1] - t[0])
    assert near.sum() * dt > 5.0
    assert _turned_rad(theta[near]) > 2 * math.pi


def test_square_as_circumscribed_circle_turns_away_without_looping(golden) -> None:
    sc, sil, _ = golden("fig5_constant")
    m = compute_metrics(sil.trace, obstacle_intervals(sc), final_goal(sc))
    box_sc, box, _ = golden("fig5_box_constant")
    m_box = compute_metrics(box.trace, obstacle_intervals(box_sc), final_goal(box_sc))
    assert m.reached_goal and m.min_clearance_m > 0.0
    # no loop: turning right, back left and into the goal adds up to less
    # than one full circle (the box run turns through several)
    assert _turned_rad(sil.trace.col("theta_true_rad")) < 2 * math.pi
    assert _turned_rad(box.trace.col("theta_true_rad")) > 4 * math.pi
    assert m.path_length_m < 0.7 * m_box.path_length_m
