"""Load-time geometry of the world format: polygon and polyline checks, occupancy maps
turned into static polygons, and the t = 0 overlap checks of shapes (shapely).

Everything here runs once, while a world is built; the per-step geometry is in
``sim.capsule_table`` (the table of capsules) and ``planners.capsules`` (the kernels).
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np

from apfcc2d.world import kept
from apfcc2d.world.errors import WorldError
from apfcc2d.world.limits import MAX_MAP_LOOPS, MAX_MAP_PIXELS, MAX_VERTICES


def rotate(pts, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    p = np.asarray(pts, float).reshape(-1, 2)
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=1)


def world_outline(o) -> np.ndarray:
    """A shape obstacle's vertices or points in world coordinates at t = 0."""
    return rotate(o.outline, o.angle) + np.asarray(o.position, float)


def shape_geometry(o):
    """The shapely geometry a shape obstacle occupies at t = 0 (its radius included)."""
    import shapely

    pts = world_outline(o)
    if o.shape == "polygon":
        g = shapely.Polygon(pts)
    else:
        g = shapely.LineString(pts)
    r = float(o.radius or 0.0)
    return g.buffer(r, quad_segs=8) if r > 0 else g


def check_shape(o: dict[str, Any], shape: str, path: str) -> None:
    """Refuse a polygon or polyline that could not be simulated (one line naming the field)."""
    if shape == "circle":
        for key in ("vertices", "points"):
            if o.get(key) is not None:
                raise WorldError(f"{path}.{key}: only a polygon or polyline has {key} "
                                 "(set shape)")
        if o.get("radius") is None:
            raise WorldError(f"{path}: missing required key 'radius'")
        return
    import shapely  # only for worlds with shapes (start-up)
    from shapely.validation import explain_validity

    key, other = ("vertices", "points") if shape == "polygon" else ("points", "vertices")
    if o.get(other) is not None:
        raise WorldError(f"{path}.{other}: a {shape} has {key}, not {other}")
    pts = o.get(key)
    if pts is None:
        raise WorldError(f"{path}: missing required key '{key}' (a {shape})")
    need = 3 if shape == "polygon" else 2
    if len(pts) > MAX_VERTICES:
        raise WorldError(f"{path}.{key}: {len(pts)} points; at most {MAX_VERTICES} in one "
                         "shape")
    if len(pts) < need:
        raise WorldError(f"{path}.{key}: a {shape} needs at least {need} points")
    if shape == "polygon":
        poly = shapely.Polygon(pts)
        if not poly.is_valid or poly.area <= 0:
            why = explain_validity(poly) if not poly.is_valid else "zero area"
            raise WorldError(f"{path}.vertices: not a simple polygon ({why})")
    else:
        length = sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
        if length <= 0:
            raise WorldError(f"{path}.points: a polyline of zero length")


# -- occupancy maps ------------------------------------------------------------------------

def map_polygons(block: dict[str, Any], base: Path) -> list[list[list[float]]]:
    """The dark pixels of a map image as simple polygons (world coordinates, no holes):
    ``_traced``'s, kept between runs under the image's bytes and the block (``kept``)."""
    path = Path(block["image"])
    if not path.is_absolute():
        path = base / path
    if not path.is_file():
        raise WorldError(f"map.image: no such file: {path}")
    _check_image_size(path)
    import pymunk
    import shapely

    try:
        image = path.read_bytes()
    except OSError:
        raise WorldError(f"map.image: cannot read {path} as an image") from None
    setting = json.dumps([float(block["resolution"]), [float(v) for v in block.get(
        "origin", (0.0, 0.0))], float(block.get("threshold", 0.5))]).encode()
    # this module's text too: a change to the tracing is a new file
    file = kept.name("map", image, setting, Path(__file__).read_bytes(),
                     pymunk.version.encode(), shapely.geos_version_string.encode())
    out = _read_polygons(kept.read(file))
    if out is None:
        out = _traced(path, block)
        kept.keep(file, json.dumps(out).encode())
    return out


def _read_polygons(text: bytes | None) -> list[list[list[float]]] | None:
    """Polygons kept as JSON (None: none kept, or not a list of [x, y] lists)."""
    try:
        out = json.loads(text) if text is not None else None
    except ValueError:
        return None
    ok = isinstance(out, list) and all(
        isinstance(r, list) and all(isinstance(v, list) and len(v) == 2 and all(
            type(c) is float for c in v) for v in r) for r in out)
    return out if ok else None


def _traced(path: Path, block: dict[str, Any]) -> list[list[list[float]]]:
    """pymunk.autogeometry.march_hard traces the boundaries between occupied and free pixels
    (on the pixel edges); the loops are combined even-odd into shapely polygons, holes are
    cut open with a vertical line through each hole, and each piece is simplified (straight
    walls keep only their corners)."""
    import cv2
    import pymunk
    import shapely
    from pymunk.autogeometry import march_hard

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise WorldError(f"map.image: cannot read {path} as an image")
    res = float(block["resolution"])
    ox, oy = (float(v) for v in block.get("origin", (0.0, 0.0)))
    thr = float(block.get("threshold", 0.5))
    h, w = img.shape
    occ = np.zeros((h + 2, w + 2), np.float32)  # a free border closes every loop
    occ[1:-1, 1:-1] = (img.astype(np.float32) / 255.0 < thr)
    if not occ.any():
        return []
    _check_loops(occ)

    rows = occ.tolist()  # Python floats: march_hard calls back once per pixel corner

    def sample(p) -> float:
        return rows[round(p[1])][round(p[0])]

    loops = march_hard(pymunk.BB(0, 0, w + 1, h + 1), w + 2, h + 2, 0.5, sample)
    region = shapely.Polygon()
    for line in loops:
        pts = np.array([(v.x, v.y) for v in line], float)
        if len(pts) < 4:
            continue
        # sample (px, py) of the padded image is pixel (px-1, py-1): world x right, y up
        wx = ox + (pts[:, 0] - 1 + 0.5) * res
        wy = oy + (h - 1 - (pts[:, 1] - 1) + 0.5) * res
        loop = shapely.Polygon(np.stack([wx, wy], axis=1)).buffer(0)
        region = region.symmetric_difference(loop)
    out = []
    for piece in _without_holes(region):
        piece = piece.simplify(0.75 * res, preserve_topology=True)
        if piece.is_empty or piece.area < 0.5 * res * res:
            continue
        ring = np.asarray(piece.exterior.coords)[:-1]
        out.append([[float(x), float(y)] for x, y in ring])
    return out


def _check_image_size(path: Path) -> None:
    """The image's size from its header, before a pixel is decoded (a PNG of a few KB may
    claim 100000 x 100000)."""
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        w, h = struct.unpack(">II", head[16:24])
    else:
        from PIL import Image, UnidentifiedImageError

        bomb, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # the size is checked here
        try:
            with Image.open(path) as im:
                w, h = im.size
        except (UnidentifiedImageError, OSError, ValueError):
            raise WorldError(f"map.image: cannot read {path} as an image") from None
        finally:
            Image.MAX_IMAGE_PIXELS = bomb
    if w * h > MAX_MAP_PIXELS:
        raise WorldError(f"map.image: {w} x {h} pixels; at most {MAX_MAP_PIXELS} (lower the "
                         "image's resolution and raise map.resolution)")


def _check_loops(occ: np.ndarray) -> None:
    """Refuse a map of many separate specks or holes: tracing them costs their square."""
    import cv2

    mask = occ.astype(np.uint8)
    loops = cv2.connectedComponents(mask, connectivity=4)[0] - 1
    loops += cv2.connectedComponents(1 - mask, connectivity=4)[0] - 2  # holes, not outside
    if loops > MAX_MAP_LOOPS:
        raise WorldError(f"map.image: {loops} separate specks and holes; at most "
                         f"{MAX_MAP_LOOPS} (clean the image)")


def _polygons(g) -> list:
    if g.is_empty:
        return []
    if g.geom_type == "Polygon":
        return [g]
    return [p for part in getattr(g, "geoms", []) for p in _polygons(part)]


def _without_holes(g) -> list:
    """Polygons without holes covering g: each hole is cut by a vertical line through it."""
    import shapely
    from shapely.ops import split

    out, todo = [], _polygons(g)
    while todo:
        p = todo.pop()
        if not p.interiors:
            out.append(p)
            continue
        x = shapely.Polygon(p.interiors[0]).representative_point().x
        (x0, y0, x1, y1) = p.bounds
        cut = shapely.LineString([(x, y0 - 1), (x, y1 + 1)])
        todo.extend(_polygons(shapely.GeometryCollection(list(split(p, cut).geoms))))
    return out


# -- t = 0 checks --------------------------------------------------------------------------

def check_shape_overlaps(w) -> None:
    """Agents' starts overlapping a shape, and starts or goals inside or touching a static
    shape (shapely STRtree: a handful of exact tests per agent)."""
    shaped = [(m, o) for m, o in enumerate(w.obstacles) if o.shape != "circle"]
    if not shaped:
        return
    import shapely  # only for worlds with shapes (start-up)

    geoms = [shape_geometry(o) for _, o in shaped]
    tree = shapely.STRtree(geoms)
    ra = np.array([a.radius for a in w.agents], float)
    for label in ("start", "goal"):
        pts = shapely.points(np.array([getattr(a, label) for a in w.agents], float))
        ai, gi = tree.query(pts, predicate="dwithin", distance=float(ra.max()))
        order = np.lexsort((gi, ai))
        for n, k in zip(ai[order], gi[order], strict=True):
            m, o = shaped[k]
            if label == "goal" and o.moves:
                continue
            if shapely.distance(pts[n], geoms[k]) <= ra[n]:
                what = "overlaps" if label == "start" else "is inside or touches static"
                raise WorldError(f"agents[{n}].{label}: {what} obstacles[{m}] ('{o.id}') "
                                 "at t = 0" if label == "start" else
                                 f"agents[{n}].goal: {what} obstacles[{m}] ('{o.id}'), "
                                 "unreachable")


def static_geometry(w) -> list:
    """Every static obstacle (circle or shape) as shapely geometry, for routes."""
    import shapely

    out = []
    for o in w.obstacles:
        if o.moves:
            continue
        if o.shape == "circle":
            out.append(shapely.Point(o.position).buffer(o.radius, quad_segs=8))
        else:
            out.append(shape_geometry(o))
    return out
