"""``"route": "visibility"``: the shortest route through the static geometry, at load time.

The static geometry (and the outside of the bounds) is grown by the agent's radius plus
its ``clearance``; the nodes are the corners of that grown geometry (pushed out a hair),
the edges every straight line that stays in the free space (shapely, one vectorised
``intersects`` over all candidate lines), and the shortest path is Dijkstra's
(``_shortest``: numpy over a dense table, scipy's only where two ways tie exactly). The
corners and which of them see each other are kept per geometry, bounds and growth
(``_graph``): the agents of a world (and a re-planned route) mostly share them, and only
the lines from their own start and goal are tested. Which corners see each other is also
kept between runs (``_seen``, in ``kept``'s folder: a file per grown geometry and corners),
so that a world run again skips that test, most of a route world's loading.

Growing uses polygons of 4 segments per quarter circle, scaled by 1/cos(pi/16) so that the
polygon contains the true grown disc: a line outside it keeps at least radius + clearance.
"""

from __future__ import annotations

import importlib.util
import math
import os
import threading
from collections import OrderedDict
from functools import cache
from typing import Any, NamedTuple

import numpy as np

from apfcc2d.world import kept

GROW = 1.0 / math.cos(math.pi / 16)  # a 16-gon scaled to contain its circle
QUAD = 4


def _blocked(geoms: list, bounds, grow: float):
    import shapely

    parts = [g.buffer(grow * GROW, quad_segs=QUAD) for g in geoms]
    if bounds is not None:
        (x0, y0), (x1, y1) = bounds
        big = shapely.box(x0 - 10 * grow - 1, y0 - 10 * grow - 1, x1 + 10 * grow + 1,
                          y1 + 10 * grow + 1)
        inner = shapely.box(x0 + grow, y0 + grow, x1 - grow, y1 - grow)
        parts.append(big.difference(inner))
    if not parts:
        return shapely.Polygon()
    return shapely.union_all(parts)


def _corners(g) -> np.ndarray:
    import shapely

    if g.is_empty:
        return np.zeros((0, 2))
    rings = shapely.get_rings(shapely.get_parts(g))
    return np.concatenate([np.asarray(r.coords)[:-1] for r in rings]) if len(rings) else \
        np.zeros((0, 2))


class _Graph(NamedTuple):
    """What every route through one static geometry at one growth shares: the grown
    geometry (prepared), the free corners, which corner pairs see each other (the pairs
    of ``np.triu_indices``), ``_centred``'s solid geometry, and the length of every line
    between two corners that see each other (inf: they do not), as a dense table."""

    blocked: Any
    corners: np.ndarray
    seen: np.ndarray
    solid: Any
    table: np.ndarray


#: the graphs of the last few (geometry, bounds, growth): agents of one world share one
_GRAPHS: OrderedDict[tuple, _Graph] = OrderedDict()
_KEEP = 8
_LOCK = threading.Lock()  # worlds may be loaded from several threads


def _graph(geoms: list, bounds, grow: float) -> _Graph:
    """The corner graph of ``geoms`` grown by ``grow``, built once per geometry, bounds and
    growth (the lines between every two corners are most of a route's cost; the agents of
    a world mostly share one growth)."""
    import shapely

    key = (tuple(shapely.to_wkb(g) for g in geoms),
           None if bounds is None else tuple(map(tuple, bounds)), float(grow))
    with _LOCK:
        if key in _GRAPHS:
            _GRAPHS.move_to_end(key)
            return _GRAPHS[key]
    blocked = _blocked(geoms, bounds, grow)
    shapely.prepare(blocked)
    # corners a little further out, so that the chord between two neighbouring corners
    # also clears the blocked polygon (its corners lie at grow * GROW)
    corners = _corners(_blocked(geoms, bounds, grow * GROW + 1e-4))
    if len(corners):
        free_c = ~shapely.intersects(blocked, shapely.points(corners))
        corners = corners[free_c]
        if bounds is not None:
            (x0, y0), (x1, y1) = bounds
            inb = ((corners[:, 0] > x0) & (corners[:, 0] < x1) & (corners[:, 1] > y0)
                   & (corners[:, 1] < y1))
            corners = corners[inb]
    seen = _seen(blocked, corners)
    graph = _Graph(blocked, corners, seen, _solid(geoms, bounds), _table(corners, seen))
    with _LOCK:
        _GRAPHS[key] = graph
        while len(_GRAPHS) > _KEEP:
            _GRAPHS.popitem(last=False)
    return graph


def _seen(blocked, corners: np.ndarray) -> np.ndarray:
    """Which corner pairs (those of ``np.triu_indices``) see each other: no line between
    them intersects ``blocked``. A pure function of the two (and of GEOS, which decides
    ``intersects``), kept between runs under their bytes (``kept``)."""
    import shapely

    ii, jj = np.triu_indices(len(corners), 1)
    if not len(ii):
        return np.zeros(0, bool)
    file = kept.name("routes", shapely.geos_version_string.encode(),
                     shapely.to_wkb(blocked), corners.tobytes())
    bits = kept.read(file)
    if bits is not None and len(bits) == (len(ii) + 7) // 8:
        return np.unpackbits(np.frombuffer(bits, np.uint8), count=len(ii)).astype(bool)
    seen = ~shapely.intersects(blocked, shapely.linestrings(
        np.stack([corners[ii], corners[jj]], axis=1)))
    kept.keep(file, np.packbits(seen).tobytes())
    return seen


def _table(corners: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(c, c): the length of the line between two corners that see each other, else inf."""
    ii, jj = np.triu_indices(len(corners), 1)
    a, b = ii[seen], jj[seen]
    table = np.full((len(corners), len(corners)), np.inf)
    table[a, b] = table[b, a] = np.hypot(*(corners[a] - corners[b]).T)
    return table


def visibility_route(start, goal, geoms: list, bounds, radius: float,
                     clearance: float) -> list[tuple[float, float]] | None:
    """The shortest route from start to goal keeping radius + clearance from every static
    geometry and from the bounds: the points after the start (the goal last), or None when
    there is none. A start or goal closer than that to the geometry is still allowed
    to leave or reach it by a straight first or last leg (at the gap it has). Kept between
    runs (``kept``) under every byte it depends on: a route world loaded again skips the
    search (its lines' tests, Dijkstra, the corners' centring)."""
    import shapely

    file = kept.name("route", _module_text(), shapely.geos_version_string.encode(),
                     shapely.__version__.encode(), np.__version__.encode(), _scipy_version(),
                     *(np.asarray(v, float).tobytes() for v in (start, goal, radius, clearance)),
                     b"" if bounds is None else np.asarray(bounds, float).tobytes(),
                     *(shapely.to_wkb(g) for g in geoms))
    data = kept.read(file)
    if data is not None and len(data) % 16 == 0:  # float64 pairs; empty: no route
        return [tuple(p) for p in np.frombuffer(data, np.float64).reshape(-1, 2).tolist()] \
            if data else None
    route = _search(start, goal, geoms, bounds, radius, clearance)
    kept.keep(file, b"" if route is None else np.array(route, np.float64).tobytes())
    return route


@cache
def _module_text() -> bytes:
    """This module's text: a change to the search is a new kept file."""
    with open(__file__, "rb") as f:
        return f.read()


def _search(start, goal, geoms: list, bounds, radius: float, clearance: float
            ) -> list[tuple[float, float]] | None:
    """``visibility_route``'s search itself."""
    grow = radius + clearance
    g = _graph(geoms, bounds, grow)
    pts = np.concatenate([np.array([start, goal], float), g.corners])
    dist, pred = _shortest(_lines(pts, g, geoms, bounds, grow))
    if not np.isfinite(dist[1]):
        return None
    route, at = [], 1
    while at != 0:
        route.append((float(pts[at, 0]), float(pts[at, 1])))
        at = int(pred[at])
    route.reverse()
    route[-1] = (float(goal[0]), float(goal[1]))
    return _merged(tuple(start), _centred(tuple(start), route, g.solid, g.blocked))


def _lines(pts: np.ndarray, g: _Graph, geoms: list, bounds, grow: float) -> np.ndarray:
    """(k, k): the length of every line between two of ``pts`` (start, goal, then the
    graph's corners) that stays in the free space, else inf; only the start's and the
    goal's lines are tested here (the corners' are the graph's)."""
    import shapely

    k = len(pts)
    # the start's pairs (row 0), then the goal's (row 1), as ``np.triu_indices`` orders them
    e_ii = np.repeat(np.array([0, 1], np.intp), [k - 1, k - 2])
    e_jj = np.concatenate([np.arange(1, k), np.arange(2, k)])
    lines = shapely.linestrings(np.stack([pts[e_ii], pts[e_jj]], axis=1))
    ok = ~shapely.intersects(g.blocked, lines)
    # A start or goal inside the grown geometry (closer than radius + clearance) may still
    # leave by a straight leg that keeps the gap it has.
    for e in (0, 1):
        p = shapely.Point(pts[e])
        if shapely.intersects(g.blocked, p):
            gap = max(0.0, float(shapely.distance(p, _blocked(geoms, bounds, 0.0)))
                      if geoms or bounds is not None else grow)
            own = _blocked(geoms, bounds, min(grow, gap * 0.99 / GROW))
            legs = (e_ii == e) | (e_jj == e)
            ok[legs] = ~shapely.intersects(own, lines[legs])
    a, b = e_ii[ok], e_jj[ok]
    w = np.full((k, k), np.inf)
    w[2:, 2:] = g.table
    w[a, b] = w[b, a] = np.hypot(*(pts[a] - pts[b]).T)
    return w


def _shortest(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dijkstra from node 0 over the symmetric table of edge lengths ``w`` (inf: no edge):
    the distances and predecessors (-9999 for none) as scipy's ``dijkstra`` gives them,
    on the way to node 1 (the goal). Each node's distance is its predecessor's plus the
    edge, as scipy adds them, and a predecessor changes only on a strictly shorter way, so
    the two agree on every node reached by one shortest way alone; where the goal's way
    passes a node two ways reach exactly alike (or an edge has length 0), scipy decides,
    as it did before (its import costs about 0.1 s, only then)."""
    k = len(w)
    if (w[np.isfinite(w)] <= 0.0).any():
        return _scipy_shortest(w)
    dist, pred = np.full(k, np.inf), np.full(k, -9999, np.int32)
    dist[0] = 0.0
    todo, tied = np.ones(k, bool), np.zeros(k, bool)
    for _ in range(k):  # set-up: one node settled per pass, as Dijkstra does
        u = int(np.argmin(np.where(todo, dist, np.inf)))
        if not todo[u] or not np.isfinite(dist[u]) or u == 1:
            break
        todo[u] = False
        way = dist[u] + w[u]
        tied |= (way == dist) & todo & np.isfinite(way)  # a second way, exactly as short
        better = (way < dist) & todo
        dist[better], pred[better], tied[better] = way[better], u, False
    at = 1
    while at > 0 and np.isfinite(dist[1]):  # the goal's way: any node on it tied?
        if tied[at]:
            return _scipy_shortest(w)
        at = int(pred[at])
    return dist, pred


def _scipy_shortest(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """scipy's Dijkstra over the edges of ``w``, in the order the routes gave them; kept
    between runs (``kept``) under w's bytes and scipy's version file, so a world whose
    route ties is loaded again without scipy's import (most of ``door_crowd``'s loading)."""
    file = kept.name("shortest", _scipy_version(), w.tobytes())
    k = len(w)
    data = kept.read(file)
    if data is not None and len(data) == 12 * k:  # float64 distances, int32 predecessors
        return (np.frombuffer(data, np.float64, k).copy(),
                np.frombuffer(data, np.int32, k, 8 * k).copy())
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    ii, jj = np.nonzero(np.triu(np.isfinite(w), 1))
    graph = coo_matrix((w[ii, jj], (ii, jj)), shape=w.shape).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if dist.dtype == np.float64 and pred.dtype == np.int32 and dist.shape == pred.shape == (k,):
        kept.keep(file, dist.tobytes() + pred.tobytes())
    return dist, pred


def _scipy_version() -> bytes:
    """The text of scipy's ``version.py`` (its version and git revision), found without
    importing scipy (b"": not found, so nothing read back matches an installed one)."""
    spec = importlib.util.find_spec("scipy")
    if spec is None or spec.origin is None:
        return b""
    try:
        with open(os.path.join(os.path.dirname(spec.origin), "version.py"), "rb") as f:
            return f.read()
    except OSError:
        return b""


def _merged(start, route: list, gap: float = 0.3) -> list:
    """Route points closer than ``gap`` to the point before them dropped (corners of one
    grown obstacle come in clusters); the goal is kept."""
    out, last = [], start
    for k, p in enumerate(route):
        if k == len(route) - 1 or np.hypot(p[0] - last[0], p[1] - last[1]) >= gap:
            out.append(p)
            last = p
    return out


def _solid(geoms: list, bounds):
    """The static geometry and a band around the bounds, prepared, as ``_centred`` pushes
    corners from it (None: nothing to push from)."""
    import shapely

    if not geoms and bounds is None:
        return None
    solid = shapely.union_all(geoms) if geoms else shapely.Polygon()
    if bounds is not None:
        (x0, y0), (x1, y1) = bounds
        box = shapely.box(x0, y0, x1, y1)
        solid = shapely.union_all([solid, box.buffer(1.0).difference(box)])
    shapely.prepare(solid)
    return solid


def _centred(start, route: list, solid, blocked, reach: float = 2.0,
             step: float = 0.05) -> list:
    """Each corner of the route pushed away from the geometry it turns around (``solid``,
    from ``_solid``), for as long as that increases its clearance (up to ``reach``): a
    corner beside a door jamb moves to the middle of the door. The legs stay in the free
    space."""
    import shapely

    if solid is None:
        return route
    pts = [start, *route]
    for k in range(1, len(pts) - 1):
        p = np.array(pts[k], float)
        near = np.asarray(shapely.shortest_line(solid, shapely.Point(p)).coords)[0]
        u = p - near
        d0 = float(np.hypot(*u))
        if d0 <= 0:
            continue
        u /= d0
        # every step out at once; the corner goes to the last before the first that gains
        # too little clearance or whose legs leave the free space
        s = np.arange(step, reach + 1e-9, step)
        q = p + s[:, None] * u
        before, after = np.broadcast_to(pts[k - 1], q.shape), np.broadcast_to(pts[k + 1], q.shape)
        legs = shapely.linestrings(np.stack([before, q, q, after], axis=1).reshape(-1, 2, 2))
        stop = ((shapely.distance(solid, shapely.points(q)) < d0 + 0.8 * s)
                | shapely.intersects(blocked, legs).reshape(-1, 2).any(axis=1))
        first = int(np.argmax(stop)) if stop.any() else len(s)
        best = q[first - 1] if first else p
        pts[k] = (float(best[0]), float(best[1]))
    return pts[1:]


def route_clearance(start, route, geoms: list) -> float:
    """The smallest distance from the polyline start -> route to the geometry."""
    import shapely

    line = shapely.LineString([tuple(start), *route])
    return float(min((shapely.distance(line, g) for g in geoms), default=math.inf))
