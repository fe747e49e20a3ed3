# SPDX-License-Identifier: MIT
"""The navigation scene suite: deterministic per (seed, family, index), every
family present and within the DBC's limits, labels from the shapely/networkx
shortest path (checked against the analytic detour round one circle), and
ambiguous scenes rejected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swipenav_sim import scenes as SC
from swipenav_sim.scenario import Obstacle
from swipenav_sim.shortest import circle_detour_length, obstacle_distance, path_exists, shortest_path


@pytest.fixture(scope="module")
def small_suite() -> list[SC.Scene]:
    # 3 scenes of each family
    return [SC.generate_scene(7, fam, k) for fam in SC.FAMILIES for k in range(3)]


# ---------------------------------------------------------------- shortest path

@pytest.mark.parametrize("quad_segs,tol", [(4, 2e-3), (16, 1e-4), (64, 1e-5)])
def test_shortest_path_round_one_circle_is_two_tangents_and_an_arc(quad_segs: int, tol: float) -> None:
    # circle r = 0.5 at (2.5, 0), body 0.2: a disc of 0.7 between (0, 0) and (5, 0)
    sp = shortest_path([Obstacle("circle", 2.5, 0.0, 0.5, 0.0)], (0, 0), (5, 0), 0.2, quad_segs=quad_segs)
    exact = circle_detour_length(2.5, 2.5, 0.7)
    assert exact == pytest.approx(2 * math.sqrt(2.5**2 - 0.7**2) + 0.7 * (math.pi - 2 * math.acos(0.7 / 2.5)))
    assert sp.reachable and sp.length_m is not None
    # inscribed polygon: never longer than the true path, and close to it
    assert sp.length_m <= exact + 1e-9
    assert sp.length_m == pytest.approx(exact, rel=tol)
    assert sp.waypoints[0] == (0.0, 0.0) and sp.waypoints[-1] == (5.0, 0.0)
    # the path bends round the disc: every waypoint is outside the inflated disc
    for x, y in sp.waypoints[1:-1]:
        assert math.hypot(x - 2.5, y) >= 0.7 * math.cos(math.pi / (4 * quad_segs)) - 1e-9


def test_shortest_path_off_centre_circle_matches_the_analytic_detour() -> None:
    # start and goal at different distances from the centre, both on the line through it
    sp = shortest_path([Obstacle("circle", 2.0, 0.0, 0.3, 0.0)], (0, 0), (6, 0), 0.2, quad_segs=64)
    assert sp.length_m == pytest.approx(circle_detour_length(2.0, 4.0, 0.5), rel=1e-5)


def test_shortest_path_is_straight_when_nothing_is_in_the_way_and_none_when_goal_is_covered() -> None:
    clear = shortest_path([Obstacle("box", 2.0, 2.0, 0.5, 0.5)], (0, 0), (4, 0), 0.2)
    assert clear.length_m == pytest.approx(4.0) and len(clear.waypoints) == 2
    inside = shortest_path([Obstacle("box", 4.0, 0.0, 0.5, 0.5)], (0, 0), (4, 0), 0.2)
    assert not inside.reachable and inside.length_m is None
    assert not path_exists([Obstacle("box", 4.0, 0.0, 0.5, 0.5)], (0, 0), (4, 0), 0.2)


def test_shortest_path_through_a_gap_in_a_wall_bends_round_both_corners() -> None:
    # wall x in [1.9, 2.1], gap y in [0.5, 1.5]; start (0, 0), goal (4, 0): over
    # the lower block, round its two top corners buffered by r = 0.2
    wall = [SC.box_between(1.9, -3.5, 2.1, 0.5), SC.box_between(1.9, 1.5, 2.1, 3.5)]
    sp = shortest_path(wall, (0, 0), (4, 0), 0.2, quad_segs=64)
    r, d = 0.2, math.hypot(1.9, 0.5)
    toward_start = math.atan2(-0.5, -1.9) % (2 * math.pi)           # from the corner back to the start
    tangent_at = toward_start - math.acos(r / d)                     # upper tangent point
    exact = 2 * (math.sqrt(d * d - r * r) + r * (tangent_at - math.pi / 2)) + 0.2
    assert sp.length_m == pytest.approx(exact, rel=1e-5)
    assert path_exists(wall, (0, 0), (4, 0), 0.49)


def _room(door: float) -> list[Obstacle]:
    """A closed room x 3..6, y -1.5..1.5 (walls 0.2 thick) with a door of
    width `door` in its west wall, centred on y = 0."""
    return [SC.box_between(2.8, 1.5, 6.2, 1.7), SC.box_between(2.8, -1.7, 6.2, -1.5),
            SC.box_between(6.0, -1.5, 6.2, 1.5),
            SC.box_between(2.8, -1.5, 3.0, -door / 2), SC.box_between(2.8, door / 2, 3.0, 1.5)]


def test_path_exists_follows_the_door_width() -> None:
    assert path_exists(_room(1.0), (0, 0), (4.5, 0), 0.49)
    assert not path_exists(_room(1.0), (0, 0), (4.5, 0), 0.51)


# ---------------------------------------------------------------- generator

def test_scenes_are_deterministic_and_independent_of_the_suite_size() -> None:
    a = SC.generate_scene(3, "cup", 2)
    assert a.as_dict() == SC.generate_scene(3, "cup", 2).as_dict()
    assert a.as_dict() != SC.generate_scene(4, "cup", 2).as_dict()
    suite = SC.generate_suite(3, len(SC.FAMILIES) * 2)
    cups = [s for s in suite if s.family == "cup"]
    assert cups and cups[0].as_dict() == SC.generate_scene(3, "cup", 0).as_dict()
    assert SC.Scene.from_dict(a.as_dict()) == a


def test_default_suite_has_at_least_300_scenes_and_every_family() -> None:
    counts = SC.family_counts(SC.DEFAULT_COUNT)
    assert sum(counts.values()) == SC.DEFAULT_COUNT >= 300
    assert set(counts) == set(SC.FAMILIES) and min(counts.values()) >= 15
    assert sum(counts[f] for f in SC.UNREACHABLE_FAMILIES) >= 30
    small = SC.family_counts(len(SC.FAMILIES))
    assert all(v == 1 for v in small.values())
    assert sum(SC.family_counts(5).values()) == 5


def test_every_scene_keeps_the_dbc_limits_and_the_suite_conventions(small_suite: list[SC.Scene]) -> None:
    for s in small_suite:
        assert 1 <= len(s.obstacles) <= 32, s.name
        for ob in s.obstacles:
            assert ob.shape in ("circle", "box")
            assert abs(ob.x) <= 30 and abs(ob.y) <= 30 and 0 < ob.half_x <= 4 and 0 <= ob.half_y <= 4
            assert round(ob.x, 3) == ob.x and round(ob.half_x, 3) == ob.half_x  # DBC's 1 mm
        assert s.start == (0.0, 0.0, 0.0)
        assert 4.0 - 1e-9 <= math.hypot(*s.goal) <= 7.0 + 1e-9, s.name
        sc = s.scenario("robust", 60.0)  # validates as a scenario file would
        assert sc.w_g == 40.0 and sc.w_o == 1.0 and sc.follow_mode == "robust"
        assert s.reachable == (s.family not in SC.UNREACHABLE_FAMILIES)
        assert (s.shortest_m is not None) == s.reachable


def test_family_properties(small_suite: list[SC.Scene]) -> None:
    by = {f: [s for s in small_suite if s.family == f] for f in SC.FAMILIES}
    ep = SC.R_B + SC.MARGIN + SC.SLACK_ENDPOINT
    for s in small_suite:
        d_s = min(obstacle_distance(o, 0, 0) for o in s.obstacles)
        d_g = min(obstacle_distance(o, *s.goal) for o in s.obstacles)
        if s.family == "start_close":
            assert 0.08 - 1e-3 <= d_s - SC.R_B <= 0.2 + 1e-3, s.name
        else:
            assert d_s >= ep, s.name
        if s.family == "goal_in_obstacle":
            assert d_g < SC.R_B, s.name
        else:
            assert d_g >= ep, s.name
    assert all(len(s.obstacles) == 32 for s in by["many32"])
    assert all(17 <= len(s.obstacles) <= 32 for s in by["clutter_dense"])
    assert all(3 <= len(s.obstacles) <= 8 for s in by["clutter_sparse"])
    assert all(s.goal[0] < 0 for s in by["goal_behind"])
    # the straight line is blocked in cups, walls and on_line scenes
    for fam in ("cup", "wall_gap", "on_line"):
        for s in by[fam]:
            assert s.shortest_m is not None and s.shortest_m > math.hypot(*s.goal) + 0.05, s.name
    # a wall's gap is 0.8-1.2 m and leaves the line y = 0 closed
    for s in by["wall_gap"]:
        (lo, hi) = sorted(s.obstacles, key=lambda o: o.y)
        gap = (hi.y - hi.half_y) - (lo.y + lo.half_y)
        assert 0.8 - 2e-3 <= gap <= 1.2 + 2e-3 and not (lo.y + lo.half_y < 0 < hi.y - hi.half_y)
    # some on_line scenes are exactly symmetric about y = 0
    many_on_line = [SC.generate_scene(7, "on_line", k) for k in range(12)]
    assert any(s.goal[1] == 0.0 and all(o.y == 0.0 for o in s.obstacles) for s in many_on_line)


# ---------------------------------------------------------------- ambiguity

def test_a_door_passable_only_without_the_margin_is_rejected_both_ways() -> None:
    # 0.5 m: a 0.4 m body passes, one keeping 0.05 + 0.03 m each side (0.56 m) does not
    v = SC.label(SC.Draft((4.5, 0.0), _room(0.5), True))
    assert not v.keep and v.why == "not passable with room to spare"
    v = SC.label(SC.Draft((4.5, 0.0), _room(0.5), False))
    assert not v.keep and v.why == "passable at the body radius"
    kept = SC.label(SC.Draft((4.5, 0.0), _room(0.7), True))
    assert kept.keep and kept.shortest.reachable
    assert SC.label(SC.Draft((4.5, 0.0), _room(0.3), False)).keep
    assert not SC.label(SC.Draft((4.5, 0.0), _room(0.3), True)).keep


def test_a_shortest_route_through_a_gap_the_floor_forbids_is_rejected() -> None:
    # a 0.45 m slot on the line in a short wall, a wide way round its ends
    wall = [SC.box_between(1.9, -1.5, 2.1, -0.225), SC.box_between(1.9, 0.225, 2.1, 1.5)]
    v = SC.label(SC.Draft((4.5, 0.0), wall, True))
    assert not v.keep and v.why == "the shortest route needs a gap the floor forbids"


def test_start_and_goal_near_obstacles_are_rejected_unless_the_family_tests_it() -> None:
    near = Obstacle("circle", 0.46, 0.0, 0.2, 0.0)  # body clearance 0.06 at the start
    assert SC.label(SC.Draft((5.0, 1.0), [near], True)).why == "start too close"
    assert SC.label(SC.Draft((5.0, 1.0), [near], True, exempt_start=True)).keep
    inside = Obstacle("circle", 0.44, 0.0, 0.2, 0.0)  # body clearance 0.04: inside the floor
    assert SC.label(SC.Draft((5.0, 1.0), [inside], True, exempt_start=True)).why == \
        "start inside the clearance floor"
    at_goal = Obstacle("box", 5.0, 1.2, 0.3, 0.1)  # 0.1 m from the goal
    assert SC.label(SC.Draft((5.0, 1.0), [at_goal], True)).why == "goal too close"
    assert SC.label(SC.Draft((5.0, 1.0), [at_goal], False, exempt_goal=True)).keep


def test_out_of_limit_tables_are_rejected() -> None:
    assert "obstacles" in SC.label(SC.Draft((5.0, 0.0), [Obstacle("circle", 3, 3 + i, 0.1, 0.0)
                                                         for i in range(33)], True)).why
    assert "size" in SC.label(SC.Draft((5.0, 0.0), [Obstacle("box", 3, 3, 4.5, 0.1)], True)).why
    assert "away" in SC.label(SC.Draft((8.0, 0.0), [Obstacle("box", 3, 3, 0.5, 0.1)], True)).why


def test_generator_gives_up_loudly_on_an_impossible_family(monkeypatch: pytest.MonkeyPatch) -> None:
    def never(rng: np.random.Generator) -> SC.Draft:
        return SC.Draft((5.0, 0.0), [Obstacle("box", 5.0, 0.0, 1.0, 1.0)], True)
    monkeypatch.setitem(SC.FAMILIES, "cup", (never, 1))
    monkeypatch.setattr(SC, "MAX_ATTEMPTS", 5)
    with pytest.raises(SC.GeneratorError, match="cup scene 0: no unambiguous scene in 5 draws"):
        SC.generate_scene(1, "cup", 0)


def test_outer_polygons_contain_the_true_shape_and_inner_ones_lie_inside_it() -> None:
    import shapely
    from swipenav_sim.shortest import inflated
    for ob in (Obstacle("circle", 1.0, 2.0, 0.3, 0.0), Obstacle("box", -1.0, 0.5, 0.4, 0.2)):
        for q in (4, 16):
            fine = inflated(ob, 0.26, 256)
            assert inflated(ob, 0.26, q, outer=True).buffer(1e-9).contains(fine)
            assert fine.buffer(1e-9).contains(inflated(ob, 0.26, q))
    # a start 0.1 m from a circle stays outside the capped, circumscribed test polygon
    near = Obstacle("circle", 0.6, 0.0, 0.5, 0.0)
    ob, infl = SC._capped(near, 0.28, 0.1, 4)
    assert 0.0 < infl < 0.1
    assert not inflated(ob, infl, 4, outer=True).contains(shapely.Point(0.0, 0.0))


def test_redrawn_scenes_say_why(small_suite: list[SC.Scene]) -> None:
    for s in small_suite:
        assert s.attempts == len(s.rejected) + 1 and all(s.rejected)
    # seed 1, clutter_medium scene 2: its first draw's shortest route used a gap the floor forbids
    s = SC.generate_scene(1, "clutter_medium", 2)
    assert s.rejected == ("the shortest route needs a gap the floor forbids",) and s.attempts == 2
