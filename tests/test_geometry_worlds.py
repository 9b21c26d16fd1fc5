"""Polygons, polylines, maps and routes in world files: what loads, what is refused, and
what the engine and the planners' input make of them."""

import math
import sys

import cv2
import numpy as np
import pytest
import shapely

from apfcc2d.planners import Capsules
from apfcc2d.planners.capsules import virtual_discs, with_virtual_discs
from apfcc2d.sim.engine import Engine
from apfcc2d.sim.simulation import Simulation
from apfcc2d.world import WorldError, build, load
from apfcc2d.world.outlines import static_geometry
from apfcc2d.world.routes import route_clearance

AGENT = {"id": "a", "start": [-6, 0], "goal": [6, 0]}


def world(obstacles, agents=None, **kw):
    return {"name": "t", "bounds": {"min": [-10, -10], "max": [10, 10]},
            "agents": agents or [AGENT], "obstacles": obstacles, **kw}


def refused(doc) -> str:
    with pytest.raises(WorldError) as e:
        build(doc)
    return str(e.value)


WALL = {"id": "w", "shape": "polyline", "points": [[0, 2], [0, 8]]}


def test_shapes_load_with_their_defaults():
    w = build(world([WALL, {"id": "p", "shape": "polygon",
                            "vertices": [[0, 0], [1, 0], [0, 1]], "position": [3, -5]}]))
    wall, poly = w.obstacles
    assert wall.radius == 0.05 and wall.position == (0.0, 0.0) and not wall.moves
    assert poly.radius == 0.0 and poly.position == (3.0, -5.0)
    assert build(world([{**WALL, "angular_velocity": 0.5}])).obstacles[0].moves


@pytest.mark.parametrize("obstacle, message", [
    ({"id": "p", "shape": "polygon", "vertices": [[0, 0], [1, 0]]},
     "obstacles[0].vertices: needs at least 3 items"),
    ({"id": "p", "shape": "polyline", "points": [[0, 0]]},
     "obstacles[0].points: needs at least 2 items"),
    ({"id": "p", "shape": "polygon", "vertices": [[0, 0], [2, 2], [2, 0], [0, 2]],
      "position": [0, 5]},
     "obstacles[0].vertices: not a simple polygon (Self-intersection[1 1])"),
    ({"id": "p", "shape": "polyline", "points": [[1, 1], [1, 1]]},
     "obstacles[0].points: a polyline of zero length"),
    ({"id": "p", "shape": "polygon"}, "obstacles[0]: missing required key 'vertices'"),
    ({"id": "p", "position": [5, 5]}, "obstacles[0]: missing required key 'radius'"),
    ({"id": "p", "radius": 1, "position": [5, 5], "points": [[0, 0], [1, 1]]},
     "obstacles[0].points: only a polygon or polyline has points"),
    ({"id": "p", "shape": "polyline", "points": [[-6, -3], [-6, 3]]},
     "agents[0].start: overlaps obstacles[0] ('p') at t = 0"),
    ({"id": "p", "shape": "polyline", "points": [[6.5, -3], [6.5, 3]]},
     "agents[0].goal: is inside or touches static obstacles[0] ('p'), unreachable"),
    ({"id": "p", "shape": "polygon", "vertices": [[-1, -1], [1, -1], [1, 1], [-1, 1]],
      "position": [6, 0]},
     "agents[0].goal: is inside or touches static obstacles[0] ('p'), unreachable"),
])
def test_refusals_name_the_field(obstacle, message):
    assert refused(world([obstacle])).startswith(message)


def test_bodies_overlapping_at_t0_are_refused():
    two = [AGENT, {"id": "b", "start": [-5.5, 0], "goal": [5, 5]}]
    assert refused(world([], agents=two)).startswith("agents[1].start: overlaps agents[0]")


def test_map_refusals(tmp_path):
    assert refused(world([], map={"image": str(tmp_path / "none.png"), "resolution": 0.1})
                   ).startswith("map.image: no such file")
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    assert refused(world([], map={"image": str(bad), "resolution": 0.1})).startswith(
        "map.image: cannot read")


def test_a_map_gives_the_expected_polygons(tmp_path):
    img = np.full((40, 60), 255, np.uint8)
    img[10:20, 5:25] = 0  # 20 x 10 pixels: 2 m x 1 m at 0.1 m/pixel
    img[25:35, 30:50] = 0
    img[27:33, 35:45] = 255  # a ring: the hole is cut open
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "w.json").write_text(
        '{"name": "m", "agents": [{"id": "a", "start": [0.6, 3.7], "goal": [5.5, 3.7]}],'
        ' "map": {"image": "m.png", "resolution": 0.1, "origin": [0, 0]}}')
    w = load(tmp_path / "w.json")
    polys = [shapely.Polygon(o.vertices) for o in w.obstacles]
    assert all(p.is_valid and not p.interiors for p in polys)
    union = shapely.union_all(polys)
    rect = shapely.box(0.5, 4.0 - 2.0, 2.5, 4.0 - 1.0)  # rows 10..20 from the top of 4 m
    ring = shapely.box(3.0, 0.5, 5.0, 1.5).difference(shapely.box(3.5, 0.7, 4.5, 1.3))
    assert union.symmetric_difference(shapely.union_all([rect, ring])).area < 1e-9
    assert [o.id for o in w.obstacles][0] == "map_0" and w.map is None


def test_a_maps_polygons_are_kept_between_runs_and_read_back_alike(tmp_path, monkeypatch):
    img = np.full((30, 40), 255, np.uint8)
    img[5:15, 5:25] = 0
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "w.json").write_text(
        '{"name": "m", "agents": [{"id": "a", "start": [0.4, 0.5], "goal": [3.7, 0.5]}],'
        ' "map": {"image": "m.png", "resolution": 0.1}}')
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path / "c"))
    read = []
    imread = cv2.imread
    monkeypatch.setattr(cv2, "imread", lambda *a: read.append(1) or imread(*a))
    first, again = load(tmp_path / "w.json"), load(tmp_path / "w.json")
    assert first.obstacles == again.obstacles and len(first.obstacles) == 1
    assert len(read) == 1  # traced once; the second load read the polygons back
    (kept,) = (tmp_path / "c").glob("map-*")
    kept.write_text("[[1, 2]]")  # not polygons: traced again
    assert load(tmp_path / "w.json").obstacles == first.obstacles and len(read) == 2
    img[5:15, 5:30] = 0  # another image: another file
    cv2.imwrite(str(tmp_path / "m.png"), img)
    assert load(tmp_path / "w.json").obstacles != first.obstacles and len(read) == 3


def _trap(**agent):
    return {"name": "trap", "bounds": {"min": [-15, -15], "max": [15, 15]},
            "agents": [{"id": "r", "start": [0, -12], "goal": [0, 12], **agent}],
            "obstacles": [{"id": "u", "shape": "polyline", "radius": 0.5,
                           "points": [[-4, -2], [-4, 4], [4, 4], [4, -2]]}]}


def test_route_exists_and_keeps_its_clearance():
    w = build(_trap(route="visibility", clearance=0.3))
    a = w.agents[0]
    assert a.path[-1] == a.goal and len(a.path) > 1
    gap = route_clearance(a.start, a.path, static_geometry(w))
    assert gap >= a.radius + 0.3 - 1e-6
    length = sum(math.dist(p, q) for p, q in zip((a.start, *a.path), a.path[1:] + (a.goal,),
                                                 strict=False))
    assert length < 2 * 24  # it goes round the trap, not the long way round the world


def test_agents_of_one_growth_share_one_corner_graph_and_get_the_routes_it_gave_alone(
        monkeypatch):
    from apfcc2d.world import routes

    doc = _trap(route="visibility", clearance=0.3)
    doc["agents"] += [{"id": "s", "start": [1, -12], "goal": [1, 12], "route": "visibility",
                       "clearance": 0.3},
                      {"id": "v", "start": [-1, -12], "goal": [-1, 12], "route": "visibility",
                       "clearance": 0.6}]
    monkeypatch.setenv("APFCC2D_CACHE_DIR", "")  # every route searched: no kept routes
    routes._GRAPHS.clear()
    both = build(doc)
    assert len(routes._GRAPHS) == 2  # two growths (0.5 + 0.3, 0.5 + 0.6), not three agents
    for k in range(3):  # each alone, from an empty cache: the same points
        routes._GRAPHS.clear()
        alone = build({**doc, "agents": [doc["agents"][k]]})
        assert alone.agents[0].path == both.agents[k].path


def test_which_corners_see_each_other_is_kept_between_runs_and_read_back_alike(
        tmp_path, monkeypatch):
    from apfcc2d.world import routes

    doc = _trap(route="visibility", clearance=0.3)
    monkeypatch.setenv("APFCC2D_CACHE_DIR", "")
    routes._GRAPHS.clear()
    fresh = build(doc).agents[0].path
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path / "c"))
    read = routes.kept.read  # whole routes are not read back here: each is searched
    monkeypatch.setattr(routes.kept, "read", lambda f: None if f.startswith("route-") else read(f))
    tested, made = [], shapely.linestrings

    def counting(coords, *a, **k):
        tested.append(len(coords))
        return made(coords, *a, **k)

    monkeypatch.setattr(shapely, "linestrings", counting)
    for _ in range(2):
        routes._GRAPHS.clear()
        assert build(doc).agents[0].path == fresh
    kept = list((tmp_path / "c").glob("routes-*"))
    corners = len(next(iter(routes._GRAPHS.values())).corners)
    pairs = corners * (corners - 1) // 2
    assert len(kept) == 1 and tested.count(pairs) == 1  # tested once, read back the second time
    kept[0].write_bytes(b"not an array")  # a damaged file is tested again and replaced
    routes._GRAPHS.clear()
    assert build(doc).agents[0].path == fresh and tested.count(pairs) == 2
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(blocker / "c"))  # cannot be made: no file
    routes._GRAPHS.clear()
    assert build(doc).agents[0].path == fresh


def _scipy_way(k, ii, jj, length):
    """scipy's Dijkstra as the routes used it: the goal's distance and its way back."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    graph = coo_matrix((length, (ii, jj)), shape=(k, k)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    return dist[1], _way(pred)


def _way(pred):
    way, at = [], 1
    while at >= 0:
        way.append(int(at))
        at = pred[at] if at != 0 else -1
    return way


@pytest.mark.parametrize("ties", [False, True])
def test_the_routes_dijkstra_finds_scipys_way_and_leaves_exact_ties_to_scipy(monkeypatch, ties):
    from apfcc2d.world import routes

    asked, scipys = [], routes._scipy_shortest
    monkeypatch.setattr(routes, "_scipy_shortest", lambda *a: asked.append(1) or scipys(*a))
    rng = np.random.default_rng(3)
    for _ in range(60):
        k = int(rng.integers(3, 40))
        ii, jj = np.triu_indices(k, 1)
        keep = rng.random(len(ii)) < 0.3
        ii, jj = ii[keep], jj[keep]
        length = (rng.integers(1, 4, len(ii)).astype(float) if ties
                  else rng.random(len(ii)) + 0.01)
        w = np.full((k, k), np.inf)
        w[ii, jj] = w[jj, ii] = length
        dist, pred = routes._shortest(w)
        want = _scipy_way(k, ii, jj, length)
        assert (dist[1], _way(pred) if np.isfinite(dist[1]) else None) == \
            (want[0], want[1] if np.isfinite(want[0]) else None)
    assert bool(asked) == ties  # distinct lengths never need scipy; small integers tie


def test_no_route_is_refused():
    doc = _trap(route="visibility", clearance=0.2)
    doc["obstacles"].append({"id": "block", "shape": "polyline", "radius": 0.5,
                             "points": [[-15, 8], [15, 8]]})
    assert refused(doc) == "agents[0].route: no route from start to goal with clearance 0.2"


def test_waypoints_end_at_the_goal():
    w = build({"name": "t", "agents": [{"id": "a", "start": [0, 0], "goal": [4, 0],
                                        "waypoints": [[2, 2]]}]})
    assert w.agents[0].path == ((2.0, 2.0), (4.0, 0.0))


def test_virtual_discs_stand_in_for_capsules():
    w = build(world([{"id": "p", "shape": "polygon", "position": [0, 3],
                      "vertices": [[-1, -1], [1, -1], [1, 1], [-1, 1]]}],
                    agents=[{"id": "a", "start": [2, 0], "goal": [-6, 0]}]))
    sim = Simulation(w)
    s = sim.sense()
    inp = sim._input(s, None, s.pi, s.pj)
    m = len(s.pos)
    assert len(inp.body_q) > m and (inp.body_capsule[m:] >= 0).all()
    assert not np.isin(m - 1, inp.pair_j)  # the polygon's own centre is never a disc
    # the corner (1, 2) is nearest: two edges meet there, it is seen once
    vd = virtual_discs(inp)
    hits = np.isclose(vd.q, [1.0, 2.0]).all(axis=1)
    assert hits.sum() == 1 and vd.gap[hits][0] == pytest.approx(math.sqrt(5) - 0.5)
    assert with_virtual_discs(inp.__class__(**{**inp.__dict__, "caps": Capsules.none()})
                              ).body_q is inp.body_q


def test_a_turning_bar_turns_and_moves_its_capsules():
    w = build(world([{"id": "bar", "shape": "polyline", "points": [[-2, 0], [2, 0]],
                      "position": [0, 5], "angular_velocity": 0.5}]))
    sim = Simulation(w)
    for _ in range(20):
        sim.advance(sim.observe())
    ang = sim.engine.angles()[1]
    assert ang == pytest.approx(0.5 * 20 * w.dt)
    a, b, va, vb = sim.shapes.place(*sim.engine.read(), sim.engine.angles())
    assert np.allclose(b[0], [2 * math.cos(ang), 5 + 2 * math.sin(ang)])
    assert np.allclose(vb[0], 0.5 * 2 * np.array([-math.sin(ang), math.cos(ang)]))


def test_a_wall_stops_an_agent_and_counts_the_contact():
    w = build(world([WALL | {"points": [[0, -5], [0, 5]], "radius": 0.1}]))
    e = Engine(w)
    for _ in range(100):
        e.step(np.array([[1.5, 0.0]]), np.zeros((1, 2)))
    x = e.read()[0][0, 0]
    assert x < -0.5 and x > -0.7
    assert e.contact_kinds["obstacle"] == 1


def test_an_agent_goes_round_a_wall():
    doc = world([WALL | {"points": [[0, -3], [0, 3]], "radius": 0.1}],
                agents=[{"id": "a", "start": [-6, 0], "goal": [6, 0], "route": "visibility"}],
                duration=40)
    from apfcc2d.recording.runner import run

    r = run(build(doc), None, video=False, trajectory=False, plots=False)
    assert r.metrics["summary"]["arrived"] == 1


def test_a_wall_of_many_pieces_pushes_as_one():
    pts = [[x, 3.0] for x in np.linspace(-8, 8, 33)]  # 32 collinear pieces
    w = build(world([{"id": "w", "shape": "polyline", "points": pts}],
                    agents=[{"id": "a", "start": [0.2, 0], "goal": [-6, 0]}]))
    sim = Simulation(w)
    s = sim.sense()
    vd = virtual_discs(sim._input(s, None, s.pi, s.pj))
    assert len(vd.i) == 1 and np.allclose(vd.q[0], [0.2, 3.0])
    # a closed square ring of 4 pieces seen from outside a corner: the corner, once
    ring = [[1, 1], [3, 1], [3, 3], [1, 3], [1, 1]]
    w = build(world([{"id": "r", "shape": "polyline", "points": ring, "position": [-6, 4]}],
                    agents=[{"id": "a", "start": [-7, 3], "goal": [6, 0]}]))
    sim = Simulation(w)
    s = sim.sense()
    vd = virtual_discs(sim._input(s, None, s.pi, s.pj))
    corner = np.isclose(vd.q, [-5.0, 5.0]).all(axis=1)
    assert corner.sum() == 1


def test_capsule_terms_equal_the_disc_law_on_virtual_discs():
    from apfcc2d.planners import get_planner
    from apfcc2d.planners.apfcc import pair_repulsion, seen_pairs
    from apfcc2d.planners.capsules import capsule_terms, virtual_cone_edges

    w = build(world([WALL | {"points": [[-3, 1.5], [3, 1.5]]}],
                    agents=[{"id": "a", "start": [1, 0], "goal": [6, 0]}]))
    sim = Simulation(w)
    s = sim.sense()
    inp = sim._input(s, None, s.pi, s.pj)
    p = {k: v.default for k, v in get_planner("apfcc").params.items()}
    f_caps, vd = capsule_terms(inp, p)
    virtual = inp.body_capsule[inp.pair_j] >= 0
    only = inp.__class__(**{**inp.__dict__, "pair_i": inp.pair_i[virtual],
                            "pair_j": inp.pair_j[virtual]})
    assert np.allclose(f_caps, pair_repulsion(only, seen_pairs(only, p), p))
    # the true cone of the wall replaces the disc's: wide, from end to end
    is_v, cones = virtual_cone_edges(inp, inp.pair_i, inp.pair_j, 1.1)
    assert is_v.any()
    k = np.flatnonzero(is_v)[0]
    assert cones.half[k] > math.radians(60)


def test_shapes_move_by_their_position_and_bounce_by_their_reach():
    sq = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    w = build(world([{"id": "box", "shape": "polygon", "vertices": sq, "position": [5, 5],
                      "velocity": [2.0, 0.0], "bounce": True},
                     {"id": "cart", "shape": "polyline", "points": [[-1, 0], [1, 0]],
                      "waypoints": [[-5, -6], [5, -6]], "speed": 1.0}]))
    sim = Simulation(w)
    xs = []
    for _ in range(80):
        sim.advance(sim.observe())
        xs.append(sim.engine.read()[0][1:3].copy())
    box = np.array([x[0] for x in xs])
    assert box[:, 0].max() <= 10 - math.sqrt(2) + 2 * 0.05 * 2  # turned back by its reach
    assert box[-1, 0] < box[:, 0].max()  # and going back
    assert np.allclose(xs[-1][1], [-5 + 80 * 0.05 - 0.05, -6], atol=0.06)


def test_scipys_way_is_kept_and_read_back_without_scipy(monkeypatch, tmp_path):
    from apfcc2d.world import routes

    w = np.full((4, 4), np.inf)
    for a, b, length in ((0, 2, 1.0), (0, 3, 1.0), (2, 1, 1.0), (3, 1, 1.0)):  # a tie
        w[a, b] = w[b, a] = length
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path))
    dist, pred = routes._scipy_shortest(w)
    assert len(list(tmp_path.iterdir())) == 1
    monkeypatch.setitem(sys.modules, "scipy.sparse", None)  # importing it now fails
    monkeypatch.setitem(sys.modules, "scipy.sparse.csgraph", None)
    again = routes._scipy_shortest(w)
    assert again[0].dtype == dist.dtype and again[1].dtype == pred.dtype
    assert again[0].tobytes() == dist.tobytes() and again[1].tobytes() == pred.tobytes()
    w[0, 2] = w[2, 0] = 1.5  # another table is not read back: it needs scipy again
    with pytest.raises(ImportError):
        routes._scipy_shortest(w)


def test_a_route_is_kept_between_runs_and_read_back_alike(tmp_path, monkeypatch):
    from apfcc2d.world import routes

    doc = _trap(route="visibility", clearance=0.3)
    monkeypatch.setenv("APFCC2D_CACHE_DIR", "")
    fresh = build(doc).agents[0].path
    monkeypatch.setenv("APFCC2D_CACHE_DIR", str(tmp_path / "c"))
    searched, search = [], routes._search
    monkeypatch.setattr(routes, "_search", lambda *a: searched.append(1) or search(*a))
    assert build(doc).agents[0].path == fresh and build(doc).agents[0].path == fresh
    assert len(searched) == 1  # searched once, read back the second time
    (file,) = (tmp_path / "c").glob("route-*")
    file.write_bytes(b"damaged")  # not float pairs: searched again
    assert build(doc).agents[0].path == fresh and len(searched) == 2
    doc["agents"][0]["clearance"] = 0.31  # another clearance: another route, searched
    assert build(doc).agents[0].path != fresh and len(searched) == 3
    walled = _trap(route="visibility", clearance=0.2)
    walled["obstacles"].append({"id": "block", "shape": "polyline", "radius": 0.5,
                                "points": [[-15, 8], [15, 8]]})
    for _ in range(2):  # no route is kept too, and refused alike
        assert refused(walled) == "agents[0].route: no route from start to goal with clearance 0.2"
    assert len(searched) == 4
