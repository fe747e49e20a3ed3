# SPDX-License-Identifier: MIT
"""Ground truth for the navigation benchmark: the shortest path a round body
can drive among the scene's obstacles, and whether one exists at all.

Computed with shapely (GEOS) and networkx, not with hand-written geometry:

* every obstacle footprint (circle or axis-aligned box) is buffered by the
  body radius (plus any margin): the body's centre must stay outside that
  configuration-space obstacle;
* the visibility graph has as nodes the start, the goal and the vertices of
  the union of the buffered polygons (exterior and hole rings: vertices
  inside another obstacle vanish in the union); an edge joins two nodes when
  the segment between them does not meet the union's interior
  (``relate_pattern 'T********'``, GEOS's exact predicate) and is tangent to
  the boundary at both ends (a shortest path only bends around convex
  corners, so other pairs are dropped before the costly test);
* networkx's Dijkstra gives the length.

Buffered arcs are polygons with ``quad_segs`` segments per quarter circle,
whose vertices lie on the true arc: the polygon is inscribed, so the length
is a slight underestimate of the true shortest path (at most about 0.8 % for
quad_segs = 4), which makes the benchmark's path ratio a little stricter,
never more lenient. With ``outer=True`` the polygon is scaled out to
circumscribe the true shape instead (its edges touch the arc), for the tests
that must not find a gap wider than it is.

``path_exists`` answers reachability from the free space's connected
components (a bounded world of +-BOUND_M m), with a finer polygonisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import networkx as nx
import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .scenario import Obstacle

BOUND_M = 45.0  # the free space is clipped to this square: beyond the DBC's +-30 m plus room
QUAD_SEGS_PATH = 4
QUAD_SEGS_EXISTS = 16
_TANGENT_EPS = 1e-12


@dataclass(frozen=True)
class ShortestPath:
    reachable: bool
    length_m: float | None          # None when not reachable
    waypoints: tuple[tuple[float, float], ...]  # start .. goal; empty when not reachable


def footprint(ob: Obstacle) -> BaseGeometry:
    """The obstacle's real footprint as a shapely geometry."""
    if ob.shape == "circle":
        return shapely.Point(ob.x, ob.y).buffer(ob.half_x, quad_segs=QUAD_SEGS_EXISTS) if ob.half_x > 0 \
            else shapely.Point(ob.x, ob.y)
    if ob.half_x > 0 and ob.half_y > 0:
        return shapely.box(ob.x - ob.half_x, ob.y - ob.half_y, ob.x + ob.half_x, ob.y + ob.half_y)
    if ob.half_x == 0 and ob.half_y == 0:
        return shapely.Point(ob.x, ob.y)
    return shapely.LineString([(ob.x - ob.half_x, ob.y - ob.half_y), (ob.x + ob.half_x, ob.y + ob.half_y)])


def inflated(ob: Obstacle | tuple[Obstacle, float], inflate: float, quad_segs: int,
             outer: bool = False) -> BaseGeometry:
    """The obstacle buffered by `inflate` [m] (a circle is buffered from its
    centre, so its polygon has quad_segs segments per quarter at the final
    radius). A (obstacle, own_inflate) pair overrides `inflate`. outer: the
    arcs' polygons circumscribe them (radius / cos(half a segment's angle))
    instead of being inscribed."""
    if isinstance(ob, tuple):
        ob, inflate = ob
    grow = 1.0 / math.cos(math.pi / (4 * quad_segs)) if outer else 1.0
    if ob.shape == "circle":
        return shapely.Point(ob.x, ob.y).buffer((ob.half_x + inflate) * grow, quad_segs=quad_segs)
    if ob.half_x > 0 and ob.half_y > 0:
        base: BaseGeometry = shapely.box(ob.x - ob.half_x, ob.y - ob.half_y, ob.x + ob.half_x, ob.y + ob.half_y)
    elif ob.half_x == 0 and ob.half_y == 0:
        base = shapely.Point(ob.x, ob.y)
    else:
        base = shapely.LineString([(ob.x - ob.half_x, ob.y - ob.half_y), (ob.x + ob.half_x, ob.y + ob.half_y)])
    return base.buffer(inflate * grow, quad_segs=quad_segs) if inflate > 0 else base


def obstacle_distance(ob: Obstacle, x: float, y: float) -> float:
    """Distance from (x, y) to the real footprint (0 inside)."""
    return float(shapely.distance(footprint(ob), shapely.Point(x, y)))


def _union(obstacles: Iterable[Obstacle | tuple[Obstacle, float]], inflate: float, quad_segs: int,
           outer: bool = False) -> BaseGeometry:
    polys = [inflated(ob, inflate, quad_segs, outer) for ob in obstacles]
    polys = [p for p in polys if not p.is_empty and p.area > 0]
    return shapely.union_all(polys) if polys else shapely.Polygon()


def path_exists(obstacles: Sequence[Obstacle | tuple[Obstacle, float]], start: Sequence[float],
                goal: Sequence[float], inflate: float, quad_segs: int = QUAD_SEGS_EXISTS,
                outer: bool = False) -> bool:
    """Whether the start and the goal lie in the same connected component of
    the free space (outside every obstacle buffered by `inflate`)."""
    s, g = shapely.Point(start[0], start[1]), shapely.Point(goal[0], goal[1])
    world = shapely.box(-BOUND_M, -BOUND_M, BOUND_M, BOUND_M)
    free = world.difference(_union(obstacles, inflate, quad_segs, outer))
    for part in getattr(free, "geoms", [free]):
        if part.contains(s):
            return bool(part.contains(g))
    return False


def _rings(geom: BaseGeometry) -> list[np.ndarray]:
    out = []
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)[:-1]  # closed ring: drop the repeated point
            if len(c) >= 3:
                out.append(c)
    return out


def shortest_path(obstacles: Sequence[Obstacle | tuple[Obstacle, float]], start: Sequence[float],
                  goal: Sequence[float], inflate: float, quad_segs: int = QUAD_SEGS_PATH,
                  outer: bool = False) -> ShortestPath:
    """Shortest path of a body of radius `inflate` from start to goal (an
    (obstacle, own_inflate) pair buffers that obstacle by its own amount)."""
    union = _union(obstacles, inflate, quad_segs, outer)
    s = (float(start[0]), float(start[1]))
    g = (float(goal[0]), float(goal[1]))
    if not union.is_empty and (union.contains(shapely.Point(s)) or union.contains(shapely.Point(g))):
        return ShortestPath(False, None, ())
    rings = _rings(union)
    if rings:
        verts = np.concatenate(rings)
        prev = np.concatenate([np.roll(r, 1, axis=0) for r in rings])
        nxt = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    else:
        verts = prev = nxt = np.zeros((0, 2))
    n_v = len(verts)
    pts = np.vstack([np.array([s, g]), verts])
    n = len(pts)
    ii, jj = np.triu_indices(n, 1)
    d = pts[jj] - pts[ii]

    def tangent(idx: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Admissible at node idx (>= 2: a vertex) for segments along dirs:
        the ring's neighbours are not on opposite sides of the line."""
        ok = np.ones(len(idx), dtype=bool)
        v = idx >= 2
        k = idx[v] - 2
        base = verts[k]
        s1 = dirs[v, 0] * (prev[k, 1] - base[:, 1]) - dirs[v, 1] * (prev[k, 0] - base[:, 0])
        s2 = dirs[v, 0] * (nxt[k, 1] - base[:, 1]) - dirs[v, 1] * (nxt[k, 0] - base[:, 0])
        scale = np.hypot(dirs[v, 0], dirs[v, 1]) * (1.0 + np.abs(base).max(axis=1))
        s1 = np.where(np.abs(s1) <= _TANGENT_EPS * scale, 0.0, s1)
        s2 = np.where(np.abs(s2) <= _TANGENT_EPS * scale, 0.0, s2)
        ok[v] = s1 * s2 >= 0.0
        return ok

    # two stages: most pairs already fail at their first end
    keep = tangent(ii, d)
    ii, jj, d = ii[keep], jj[keep], d[keep]
    keep = tangent(jj, -d) & (np.hypot(d[:, 0], d[:, 1]) > 0)
    ii, jj = ii[keep], jj[keep]
    if n_v and len(ii):
        shapely.prepare(union)
        lines = shapely.linestrings(np.stack([pts[ii], pts[jj]], axis=1))
        free = ~shapely.relate_pattern(union, lines, "T********")
        ii, jj = ii[free], jj[free]
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    lengths = np.hypot(*(pts[jj] - pts[ii]).T)
    graph.add_weighted_edges_from(zip(ii.tolist(), jj.tolist(), lengths.tolist()))
    try:
        length, nodes = nx.single_source_dijkstra(graph, 0, 1)
    except nx.NetworkXNoPath:
        return ShortestPath(False, None, ())
    return ShortestPath(True, float(length), tuple((float(pts[k, 0]), float(pts[k, 1])) for k in nodes))


def circle_detour_length(d_start: float, d_goal: float, radius: float) -> float:
    """Analytic shortest path around one disc of `radius` whose centre lies on
    the straight segment from start to goal, d_start and d_goal from the
    centre: two tangents plus the arc between the tangent points (used by the
    tests as the reference for shortest_path)."""
    t1 = math.sqrt(d_start * d_start - radius * radius)
    t2 = math.sqrt(d_goal * d_goal - radius * radius)
    # angle at the centre between the tangent points
    a1 = math.acos(radius / d_start)
    a2 = math.acos(radius / d_goal)
    arc = radius * (math.pi - a1 - a2)
    return t1 + t2 + arc
