"""What a world may cost, declared once, and checked from the declaration (counts, sizes,
an image's header) before anything that big is built or allocated.

Each limit is far beyond any world that runs in reasonable time, and each refusal is one
line naming the field. Physics cost: chipmunk's spatial hash (``sim.engine``) puts every
shape into each cell its bounding box covers (measured about 3 ns a cell), static shapes
once and moving ones again at every physics step, so a shape huge against the cell size
(twice the median circle radius) would stall ``space.add`` for minutes.
"""

from __future__ import annotations

import math

import numpy as np

from apfcc2d.world.errors import WorldError

MAX_WORLD_BYTES = 64 * 2**20  # a world file: 100000 bodies take about 15 MB
MAX_VERTICES = 5_000  # one polygon or polyline (convex decomposition: 60 ms at 4000)
MAX_WORLD_VERTICES = 500_000  # all shapes together; convex pieces <= vertices - 2
MAX_HASH_CELLS = 50_000_000  # static shapes and walls, hashed once (about 0.15 s)
MAX_MOVING_CELLS = 5_000_000  # moving shapes, hashed every physics step (about 15 ms)
MAX_MAP_PIXELS = 4_000_000  # an occupancy image (2000 x 2000: about 5 s to trace)
MAX_MAP_LOOPS = 500  # separate specks and holes of a map (the tracing grows with their square)
MAX_LATENCY_BYTES = 256 * 2**20  # the sensing ring: latency steps x bodies x 40 bytes
MAX_BODIES = 100_000  # agents and obstacles of one world
MAX_GENERATED = 100_000  # bodies one generator block may add
MAX_CROWD = 2_000  # a crowd block places each obstacle clear of all before it (n squared)
MAX_SEEDS = 100_000  # seeds of one sweep
MAX_JOBS = 1_000_000  # runs of one sweep (worlds x planners x seeds x values)


def check_vertices(pts: list, key: str, total: int) -> int:
    """The running vertex count with this shape, or a WorldError naming ``key``."""
    if len(pts) > MAX_VERTICES:
        raise WorldError(f"{key}: {len(pts)} points; at most {MAX_VERTICES} in one shape")
    total += len(pts)
    if total > MAX_WORLD_VERTICES:
        raise WorldError(f"{key}: more than {MAX_WORLD_VERTICES} shape points in the world")
    return total


def hash_cell(w) -> float:
    """The spatial hash's cell size, as ``sim.engine`` chooses it: twice the median circle."""
    r = [a.radius for a in w.agents] + [o.radius for o in w.obstacles if o.shape == "circle"]
    return 2.0 * float(np.sort(np.asarray(r, float))[len(r) // 2])


def _box_cells(w_: float, h_: float, cell: float) -> float:
    return (w_ / cell + 2.0) * (h_ / cell + 2.0)


def shape_cells(o, cell: float) -> float:
    """Cells a shape obstacle covers in the hash (moving: the box of its turning circle)."""
    pts = np.asarray(o.outline, float).reshape(-1, 2)
    r = float(o.radius or 0.0)
    if o.moves:
        reach = 2.0 * (float(np.hypot(pts[:, 0], pts[:, 1]).max()) + r)
        return _box_cells(reach, reach, cell)
    c, s = math.cos(o.angle), math.sin(o.angle)
    x, y = c * pts[:, 0] - s * pts[:, 1], s * pts[:, 0] + c * pts[:, 1]
    if o.shape == "polyline":  # one box per segment
        dx, dy = np.abs(np.diff(x)) + 2 * r, np.abs(np.diff(y)) + 2 * r
        return float(np.sum((dx / cell + 2.0) * (dy / cell + 2.0)))
    return _box_cells(np.ptp(x) + 2 * r, np.ptp(y) + 2 * r, cell)


def check_physics_cost(w) -> None:
    """Refuse shapes and walls whose hashing would stall the physics (see the module)."""
    cell = hash_cell(w)
    static = moving = 0.0
    if w.bounds is not None:
        (x0, y0), (x1, y1) = w.bounds
        static += 2 * (_box_cells(x1 - x0, 0.0, cell) + _box_cells(0.0, y1 - y0, cell))
        if static > MAX_HASH_CELLS:
            raise WorldError(f"bounds: walls {x1 - x0:g} x {y1 - y0:g} m against bodies of "
                             f"radius {cell / 2:g} m are too costly for the physics (more "
                             f"than {MAX_HASH_CELLS} hash cells)")
    for n, o in enumerate(w.obstacles):
        if o.shape == "circle":
            continue
        cells = shape_cells(o, cell)
        if o.moves:
            moving += cells
        else:
            static += cells
        if static > MAX_HASH_CELLS or moving > MAX_MOVING_CELLS:
            limit = MAX_MOVING_CELLS if o.moves else MAX_HASH_CELLS
            raise WorldError(f"obstacles[{n}]: the shape is too large against bodies of "
                             f"radius {cell / 2:g} m (the physics would hash more than "
                             f"{limit} cells{' a step' if o.moves else ''}); make it smaller "
                             "or split it")


def check_latency(steps: int, bodies: int, path: str, latency: float) -> None:
    """The sensing ring holds ``steps`` pictures of every body: refuse what would not fit."""
    if (steps + 1) * bodies * 40 > MAX_LATENCY_BYTES:
        raise WorldError(f"{path}.latency: {latency:g} s is {steps} steps; a picture that "
                         f"old of {bodies} bodies needs more than "
                         f"{MAX_LATENCY_BYTES // 2**20} MB")
