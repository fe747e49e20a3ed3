# SPDX-License-Identifier: MIT
"""The reference guide planner (docs/navigation.md section 3) on geometry
whose answer is known: exact blocking against a brute-force rational check,
the shortest way round a circle against the analytic octagon path, a wall's
gap, enclosed goals, goals in obstacles, the tie rule and the choice of
inflation level."""

from __future__ import annotations

import math
import random
from fractions import Fraction

import numpy as np
import pytest

from swipenav_sim import reference_nav as N

RB, M, T = N.fx_ratio(20, 100), N.fx_ratio(5, 100), N.fx_ratio(10, 100)


def fx(v: float) -> int:
    return N.fx_of_signal(v, 1000)


def circle(x: float, y: float, r: float) -> N.TableEntry:
    return N.TableEntry.from_signals(0, x, y, r, 0.0)


def box(x: float, y: float, hx: float, hy: float) -> N.TableEntry:
    return N.TableEntry.from_signals(1, x, y, hx, hy)


def plan(entries, goal, start=(0, 0), rb=RB, m=M, t=T) -> N.GuidePlan:
    return N.plan_guide(list(enumerate(entries)), start, (fx(goal[0]), fx(goal[1])), rb, m, t)


def crossing_y(p: N.GuidePlan, x_units: int) -> float:
    """y [m] where the plan's polyline crosses x = x_units."""
    for (ax, ay), (bx, by) in zip(p.points_units, p.points_units[1:]):
        if (ax - x_units) * (bx - x_units) <= 0 and ax != bx:
            return (ay + (by - ay) * (x_units - ax) / (bx - ax)) / 1024.0
    raise AssertionError("the path does not cross")


def test_quantisation_is_round_half_up_of_the_firmware_q16_value() -> None:
    assert N.q_fx(N.fx_ratio(20, 100)) == 205   # 0.2 m: 13107 -> (13107 + 32) >> 6
    assert N.q_fx(fx(0.05)) == 51
    assert N.q_fx(32) == 1 and N.q_fx(31) == 0 and N.q_fx(-32) == 0 and N.q_fx(-33) == -1
    assert N.q_float(0.5 / 1024) == 1 and N.q_float(-0.5 / 1024) == 0


def test_octagon_contains_its_inflated_circle_and_touches_it() -> None:
    e = circle(1.0, -2.0, 0.3)
    o = N.build_octagons([(0, e)], (0, 0), (10_000, 0), 307)[0]
    rho = 307 + 307
    assert (o.a, o.b, o.c) == (rho, rho, round(rho * math.sqrt(2)))
    for vx, vy in o.vertices():  # vertices outside the circle, faces tangent (to rounding)
        assert math.hypot(vx - o.cx, vy - o.cy) > rho
    assert math.hypot(o.c / 2, o.c / 2) == pytest.approx(rho, abs=1.0)


def brute_blocked(p, q, ctr, A, B, C) -> bool:
    """Independent exact check: the open set {t in (0,1)} of all four slabs
    as Fractions."""
    lo, hi = Fraction(0), Fraction(1)
    x0, y0 = p[0] - ctr[0], p[1] - ctr[1]
    dx, dy = q[0] - p[0], q[1] - p[1]
    for s0, ds, bnd in ((x0, dx, A), (y0, dy, B), (x0 + y0, dx + dy, C), (x0 - y0, dx - dy, C)):
        if ds == 0:
            if abs(s0) >= bnd:
                return False
            continue
        t1, t2 = Fraction(-bnd - s0, ds), Fraction(bnd - s0, ds)
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return lo < hi


def test_blocking_is_exact_against_a_rational_brute_force() -> None:
    rng = random.Random(8)
    for _ in range(300):
        ctr = (rng.randint(-50, 50), rng.randint(-50, 50))
        A, B = rng.randint(1, 40), rng.randint(1, 40)
        C = rng.randint(max(A, B), A + B)
        p = (rng.randint(-90, 90), rng.randint(-90, 90))
        qs = [(rng.randint(-90, 90), rng.randint(-90, 90)) for _ in range(20)]
        # grazing cases: endpoints on the slab boundaries
        qs += [(ctr[0] + A, ctr[1] + rng.randint(-B, B)), (ctr[0] - A, p[1]), (p[0], ctr[1] + B)]
        got = N.blocked_by(p[0], p[1], np.array([q[0] for q in qs], dtype=np.int64),
                           np.array([q[1] for q in qs], dtype=np.int64), np.array([ctr[0]], dtype=np.int64),
                           np.array([ctr[1]], dtype=np.int64), np.array([A], dtype=np.int64),
                           np.array([B], dtype=np.int64), np.array([C], dtype=np.int64))[0]
        want = [brute_blocked(p, q, ctr, A, B, C) for q in qs]
        assert list(got) == want


def test_a_segment_along_an_octagon_face_is_not_blocked_by_it() -> None:
    o = N.build_octagons([(0, box(0.0, 0.0, 0.5, 0.3))], (-3000, 0), (3000, 0), 300)[0]
    v = o.vertices()
    e = N.NAV_PLAN_EPS
    args = (np.array([o.cx]), np.array([o.cy]), np.array([o.a - e]), np.array([o.b - e]), np.array([o.c - e]))
    for k in range(8):  # every face, and a chord through the middle
        a, b = v[k], v[(k + 1) % 8]
        assert not N.blocked_by(a[0], a[1], np.array([b[0]]), np.array([b[1]]), *args)[0, 0]
    assert N.blocked_by(v[0][0], v[0][1], np.array([v[4][0]]), np.array([v[4][1]]), *args)[0, 0]


def test_no_obstacle_gives_the_goal_alone() -> None:
    p = plan([], (5.0, 0.3))
    assert p.status == N.PLAN_OK and p.level == 1
    assert p.waypoints_fx == [(fx(5.0), fx(0.3))] and p.nodes == [0, 1]


def test_one_circle_on_the_line_goes_round_on_the_analytic_octagon_path() -> None:
    p = plan([circle(2.5, 0.0, 0.3)], (5.0, 0.0))
    assert p.status == N.PLAN_OK and p.level == 1
    # octagon circumscribing the circle of radius 0.3 + rho_1 (rho_1 = 0.2 + 0.1
    # quantised): start -> the vertex pair at the flat top (or bottom) -> goal
    R = (N.q_fx(fx(0.3)) + 205 + 102) / 1024
    half = R * math.tan(math.pi / 8)
    analytic = 2 * math.hypot(2.5 - half, R) + 2 * half
    assert p.length_units / 1024 == pytest.approx(analytic, abs=0.003)
    assert len(p.waypoints_fx) == 3 and p.waypoints_fx[-1] == (fx(5.0), 0)


def mirrored_length(p: N.GuidePlan) -> int:
    pts = [(x, -y) for x, y in p.points_units]
    return sum(math.isqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2) for a, b in zip(pts, pts[1:]))


@pytest.mark.parametrize("goal_x", [5.0, -5.0])
def test_a_symmetric_tie_goes_the_tie_rules_way_every_time(goal_x: float) -> None:
    """A circle exactly on the line: both ways round have the same integer
    length (mirror), so the side is the tie rule's, not geometry's: of the
    open nodes of equal f the smallest index goes first, so the +y vertices
    (k = 1, 2) are expanded first and G (node 1) is closed through them
    before the -y side can offer its equal cost."""
    plans = [plan([circle(goal_x / 2, 0.0, 0.3)], (goal_x, 0.0)) for _ in range(3)]
    p = plans[0]
    assert all(q.nodes == p.nodes and q.waypoints_fx == p.waypoints_fx for q in plans)
    assert mirrored_length(p) == p.length_units
    assert all(y > 0 for _x, y in p.points_units[1:-1])
    assert set(p.nodes[1:-1]) == {2 + 1, 2 + 2}


def test_an_obstacle_off_the_line_is_passed_on_its_short_side() -> None:
    p = plan([circle(2.5, 0.05, 0.3)], (5.0, 0.0))
    assert all(y < 0 for _x, y in p.points_units[1:-1])


def wall_with_gap(x: float, y_lo: float, y_hi: float, extent: float = 4.0) -> list[N.TableEntry]:
    lower_c, upper_c = (y_lo - extent) / 2, (y_hi + extent) / 2
    return [box(x, lower_c, 0.1, (y_lo + extent) / 2), box(x, upper_c, 0.1, (extent - y_hi) / 2)]


def test_a_wall_with_one_gap_is_crossed_through_the_gap() -> None:
    p = plan(wall_with_gap(2.5, 0.6, 1.6), (5.0, 0.0))
    assert p.status == N.PLAN_OK and p.level == 1
    y = crossing_y(p, N.q_fx(fx(2.5)))
    assert 0.6 + 0.3 - 0.01 < y < 1.6 - 0.3 + 0.01  # inside the gap, the body's inflation off its edges


def room(cx: float, cy: float, half: float, door: float | None) -> list[N.TableEntry]:
    """A square room of 0.1 m walls; door: its width in the wall facing -x."""
    w = 0.05
    walls = [box(cx + half, cy, w, half + w), box(cx, cy + half, half + w, w), box(cx, cy - half, half + w, w)]
    if door is None:
        walls.append(box(cx - half, cy, w, half + w))
    else:
        seg = (2 * half + 2 * w - door) / 4  # half length of each piece beside the door
        walls += [box(cx - half, cy + door / 2 + seg, w, seg), box(cx - half, cy - door / 2 - seg, w, seg)]
    return walls


def test_a_goal_enclosed_by_boxes_has_no_path() -> None:
    p = plan(room(3.0, 0.0, 1.0, None), (3.0, 0.0))
    assert p.status == N.PLAN_NO_PATH and p.waypoints_fx == []


def test_a_door_narrower_than_level_1_is_passed_at_level_2() -> None:
    # level 1 needs 2 (0.2 + 0.1) = 0.6 m, level 2 2 (0.2 + 0.05 + 0.01) = 0.52 m
    p = plan(room(3.0, 0.0, 1.0, 0.56), (3.0, 0.0))
    assert p.status == N.PLAN_OK and p.level == 2
    assert abs(crossing_y(p, N.q_fx(fx(2.0)))) < 0.02
    # wide enough for level 1: the same way, not 10 % shorter at level 2; too narrow for level 2: no path
    assert plan(room(3.0, 0.0, 1.0, 0.64), (3.0, 0.0)).level == 1
    assert plan(room(3.0, 0.0, 1.0, 0.50), (3.0, 0.0)).status == N.PLAN_NO_PATH


def wall_with_two_gaps(b_lo: float, b_hi: float) -> list[N.TableEntry]:
    """A wall across x = 2.5 from y = -4 to 4 with a 0.56 m gap on the line
    (level 2 only) and a 1 m gap [b_lo, b_hi] above it (level 1 too)."""
    def piece(lo: float, hi: float) -> N.TableEntry:
        return box(2.5, (lo + hi) / 2, 0.05, (hi - lo) / 2)
    return [piece(-4.0, -0.28), piece(0.28, b_lo), piece(b_hi, 4.0)]


def test_level_2_is_taken_when_more_than_10_percent_shorter() -> None:
    p = plan(wall_with_two_gaps(2.5, 3.5), (5.0, 0.0))
    assert p.status == N.PLAN_OK and p.level == 2
    assert abs(crossing_y(p, N.q_fx(fx(2.5)))) < 0.02
    l1 = N.astar((0, 0), (5120, 0), N.build_octagons(list(enumerate(wall_with_two_gaps(2.5, 3.5))), (0, 0),
                                                        (5120, 0), 205 + 102))[2]
    assert p.length_units * 11 < l1 * 10


def test_level_1_is_kept_when_level_2_is_not_10_percent_shorter() -> None:
    p = plan(wall_with_two_gaps(0.6, 1.6), (5.0, 0.0))
    assert p.status == N.PLAN_OK and p.level == 1
    y = crossing_y(p, N.q_fx(fx(2.5)))
    assert 0.6 + 0.29 < y < 1.6 - 0.29
    l2 = N.astar((0, 0), (5120, 0), N.build_octagons(list(enumerate(wall_with_two_gaps(0.6, 1.6))), (0, 0),
                                                        (5120, 0), 205 + 51 + 10))[2]
    assert l2 < p.length_units and not l2 * 11 < p.length_units * 10


def test_no_level_2_when_the_target_is_already_at_the_margin() -> None:
    # c* = m + 0.01 quantised: level 2 would not be narrower, so it is not tried
    p = plan(room(3.0, 0.0, 1.0, 0.56), (3.0, 0.0), t=fx(0.06))
    assert p.status == N.PLAN_OK and p.level == 1  # 0.56 > 2 (0.2 + 0.06)
    p = plan(room(3.0, 0.0, 1.0, 0.51), (3.0, 0.0), t=fx(0.06))
    assert p.status == N.PLAN_NO_PATH


@pytest.mark.parametrize("goal", [(2.5, 0.0), (2.5, 0.52), (2.0, 0.1)])
def test_a_goal_in_or_too_near_an_obstacle_is_goal_in_obstacle(goal) -> None:
    # circle r 0.3 at (2.5, 0): d(goal) < r_b + m = 0.25 at all three goals
    p = plan([circle(2.5, 0.0, 0.3)], goal)
    assert p.status == N.PLAN_GOAL_IN_OBSTACLE


def test_a_goal_just_outside_the_floor_is_planned_to() -> None:
    p = plan([circle(2.5, 0.0, 0.3)], (2.5, 0.56))  # d = 0.26 >= 0.25
    assert p.status == N.PLAN_OK
    assert p.waypoints_fx[-1] == (fx(2.5), fx(0.56))


def test_an_obstacle_around_the_start_is_left_out_and_the_others_shrink() -> None:
    entries = [circle(0.0, 0.0, 0.5), circle(0.6, 0.0, 0.3)]
    octs = N.build_octagons(list(enumerate(entries)), (0, 0), (5120, 0), 307)
    assert [o.table_index for o in octs] == [1]  # the robot is inside obstacle 0
    o = octs[0]
    # obstacle 1's octagon is shrunk so the start stays E units outside it
    assert N.octagon_distance(entries[1], 0, 0) - N.NAV_ENDPOINT_EPS == o.a - N.q_fx(fx(0.3))


def test_vertices_inside_another_octagon_are_not_used() -> None:
    # two overlapping circles across the line: the path must go round both
    p = plan([circle(2.3, 0.0, 0.3), circle(2.7, 0.0, 0.3)], (5.0, 0.0))
    assert p.status == N.PLAN_OK
    for x, y in p.points_units[1:-1]:
        for o in p.octagons:
            rx, ry = abs(x - o.cx), abs(y - o.cy)
            e = N.NAV_PLAN_EPS
            assert not (rx < o.a - e and ry < o.b - e and rx + ry < o.c - e)


def slalom() -> list[N.TableEntry]:
    """22 walls alternating across a closed tube: the way through needs a
    vertex pair at every wall's free end (32 obstacles in all)."""
    walls = [box(1.0 + i, 0.4 if i % 2 else -0.4, 0.05, 2.0) for i in range(22)]
    tube = [box(3.3 + 8 * j, s * 2.5, 4.0, 0.1) for j in range(4) for s in (1, -1)]
    return walls + tube + [box(-0.6, 0.0, 0.05, 2.6), box(24.5, 0.0, 0.05, 2.6)]


def test_a_path_with_more_than_48_waypoints_is_truncated() -> None:
    p = plan(slalom(), (23.5, 0.0))
    assert p.status == N.PLAN_OK
    assert len(p.points_units) - 1 > N.NAV_MAX_WAYPOINTS
    assert p.truncated and len(p.waypoints_fx) == N.NAV_MAX_WAYPOINTS
    assert p.waypoints_fx[-1] == (p.points_units[48][0] << 6, p.points_units[48][1] << 6)
    # it weaves: every wall is passed at its free end
    for i in range(22):
        y = crossing_y(p, N.q_fx(fx(1.0 + i)))
        assert (y > 1.6 + 0.25) if i % 2 == 0 else (y < -1.6 - 0.25)
