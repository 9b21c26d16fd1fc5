"""What a schema cannot say: sizes that could never run, ids, geometry at t = 0, and how
many physics substeps keep bodies from tunnelling."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from apfcc2d.behaviors import get_behavior
from apfcc2d.world.errors import WorldError
from apfcc2d.world.limits import MAX_BODIES, MAX_WORLD_VERTICES, check_physics_cost
from apfcc2d.world.outlines import check_shape_overlaps
from apfcc2d.world.robot import check_robots
from apfcc2d.world.spec import World

MAX_STEPS = 10**8
TRAIL_BUDGET = 32_000_000  # trail samples x agents held for the video (16 bytes each)


def check_sizes(w: World) -> None:
    """Worlds that validate but could never run: too many steps, bodies or trail samples."""
    if w.duration / w.dt > MAX_STEPS:
        raise WorldError(f"duration: {w.duration:g} s at dt {w.dt:g} is more than {MAX_STEPS} "
                         "steps")
    if len(w.agents) + len(w.obstacles) > MAX_BODIES:
        raise WorldError(f"agents: more than {MAX_BODIES} bodies in all")
    for n, a in enumerate(w.agents):
        if a.radius < 1e-3:
            raise WorldError(f"agents[{n}].radius: must be >= 0.001")
        if a.mass < 1e-6:
            raise WorldError(f"agents[{n}].mass: must be >= 1e-06")
    for n, o in enumerate(w.obstacles):
        if o.shape == "circle" and o.radius < 1e-3:
            raise WorldError(f"obstacles[{n}].radius: must be >= 0.001")
    if sum(len(o.outline) for o in w.obstacles if o.shape != "circle") > MAX_WORLD_VERTICES:
        raise WorldError(f"obstacles: more than {MAX_WORLD_VERTICES} shape points in all")
    check_physics_cost(w)
    r = w.render
    samples = (r.trail_seconds * r.fps / r.speed) * len(w.agents)
    if r.trails and samples > TRAIL_BUDGET:
        raise WorldError("render.trail_seconds: trails this long for this many agents need "
                         "too much memory; shorten them, raise render.speed, or set "
                         "render.trails false")


def check_semantics(w: World) -> None:
    """What a schema cannot say: ids, geometry at t = 0, bounds."""
    check_sizes(w)
    seen: dict[str, str] = {}
    for kind, items in (("agents", w.agents), ("obstacles", w.obstacles)):
        for n, it in enumerate(items):
            if it.id in seen:
                raise WorldError(f"{kind}[{n}].id: duplicate id '{it.id}' (also {seen[it.id]})")
            seen[it.id] = f"{kind}[{n}]"
    if w.bounds is not None:
        (x0, y0), (x1, y1) = w.bounds
        if not (x0 < x1 and y0 < y1):
            raise WorldError("bounds: min must be below max in both x and y")

        seam = w.periodic or {}  # a body may sit across a periodic axis's seam

        def outside(p, r):
            return not (("x" in seam or x0 + r <= p[0] <= x1 - r)
                        and ("y" in seam or y0 + r <= p[1] <= y1 - r))

        for n, a in enumerate(w.agents):
            for key in ("start", "goal"):
                if outside(getattr(a, key), a.radius):
                    raise WorldError(f"agents[{n}].{key}: the agent does not fit inside bounds")
        for n, o in enumerate(w.obstacles):
            if o.shape != "circle":
                continue  # a wall may well meet the bounds
            pts = o.waypoints or (o.position,)
            if any(outside(p, o.radius) for p in pts):
                raise WorldError(f"obstacles[{n}]: does not fit inside bounds")
    elif any(o.bounce for o in w.obstacles):
        n = next(n for n, o in enumerate(w.obstacles) if o.bounce)
        raise WorldError(f"obstacles[{n}].bounce: needs the world's bounds to bounce off")
    for n, o in enumerate(w.obstacles):
        if o.waypoints and any(
            math.dist(a, b) == 0 for a, b in zip(o.waypoints, o.waypoints[1:], strict=False)
        ):
            raise WorldError(f"obstacles[{n}].waypoints: two consecutive waypoints are equal")
    check_overlaps(w)
    check_periodic(w)
    for n, a in enumerate(w.agents):
        if a.max_angular_acceleration is not None and (
                a.kinematics is None or a.kinematics["type"] == "holonomic"):
            raise WorldError(f"agents[{n}].max_angular_acceleration: a holonomic agent has no "
                             "heading of its own to turn (give it a steered kinematics)")
    check_robots(w)
    check_shape_overlaps(w)


DENSE = 65_536  # cells (points squared) up to which a dense distance matrix is cheaper
# than k-d trees and scipy's import (0.34 s): a ring of 256 agents is checked in 2 ms


def _close_pairs(p: np.ndarray, reach: float) -> np.ndarray:
    """(k, 2) index pairs i < j of points within about reach (a superset: the caller
    tests each exactly): dense for few points, a k-d tree for many."""
    if len(p) * len(p) <= DENSE:
        i, j = np.triu_indices(len(p), 1)
        keep = np.hypot(*(p[i] - p[j]).T) <= reach * (1 + 1e-9)
        return np.stack([i[keep], j[keep]], axis=1)
    from scipy.spatial import cKDTree  # scipy loads when first needed (start-up)

    return cKDTree(p).query_pairs(reach * (1 + 1e-9), output_type="ndarray")


def _near(pts: np.ndarray, centres: np.ndarray, reach: float) -> list[list[int]]:
    """For each point, the centres within about reach (a superset, as ``_close_pairs``)."""
    if len(pts) * len(centres) <= DENSE:
        d = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1])
        return [np.flatnonzero(row <= reach * (1 + 1e-9)).tolist() for row in d]
    from scipy.spatial import cKDTree

    return cKDTree(centres).query_ball_point(pts, reach * (1 + 1e-9))


def check_overlaps(w: World) -> None:
    """Agents overlapping each other or an obstacle at t = 0, goals inside static obstacles
    (k-d trees for many bodies, so that a world of 100k bodies is checked in a moment)."""
    starts = np.array([a.start for a in w.agents], float)
    goals = np.array([a.goal for a in w.agents], float)
    ra = np.array([a.radius for a in w.agents], float)
    pairs = _close_pairs(starts, 2 * float(ra.max()))
    if len(pairs):
        d = np.hypot(*(starts[pairs[:, 0]] - starts[pairs[:, 1]]).T)
        bad = pairs[d < ra[pairs[:, 0]] + ra[pairs[:, 1]]]
        if len(bad):
            n, m = sorted(bad[np.lexsort((bad[:, 0], bad[:, 1]))][0])
            raise WorldError(f"agents[{m}].start: overlaps agents[{n}] ('{w.agents[n].id}') "
                             "at t = 0")
    circles = [m for m, o in enumerate(w.obstacles) if o.shape == "circle"]
    if not circles:
        return
    op = np.array([w.obstacles[m].position for m in circles], float)
    ro = np.array([w.obstacles[m].radius for m in circles], float)
    static = np.array([not w.obstacles[m].moves for m in circles], bool)
    reach = float(ra.max() + ro.max())
    for label, pts, only_static in (("start", starts, False), ("goal", goals, True)):
        near = _near(pts, op, reach)
        for n, js in enumerate(near):  # candidates only: a handful per agent
            for m in sorted(js):
                if only_static and not static[m]:
                    continue
                if math.dist(pts[n], op[m]) < ra[n] + ro[m]:
                    o, m = w.obstacles[circles[m]], circles[m]
                    if label == "start":
                        raise WorldError(f"agents[{n}].start: overlaps obstacles[{m}] "
                                         f"('{o.id}') at t = 0")
                    raise WorldError(f"agents[{n}].goal: inside static obstacles[{m}] "
                                     f"('{o.id}'), unreachable")


def _top_speed(o) -> float:
    """The fastest an obstacle moves: its script's speed, or its behaviour's limit."""
    if o.behavior is not None:
        return get_behavior(o.behavior["type"]).top_speed(o.behavior)
    turn = abs(o.angular_velocity) * max((math.hypot(*p) for p in o.outline), default=0.0)
    return max(o.speed if o.waypoints else 0.0, math.hypot(*o.velocity)) + turn


def with_substeps(w: World, asked: int | None) -> World:
    """Guard against tunnelling: no body may move more than half the thinnest pair's
    radius sum within one physics step. Substep automatically, and say so."""
    speeds = [a.max_speed for a in w.agents] + [_top_speed(o) for o in w.obstacles]
    # a polygon is as thick as its body: only circles and polylines can be passed through
    radii = sorted([a.radius for a in w.agents]
                   + [o.radius for o in w.obstacles if o.shape != "polygon"])
    thinnest = radii[0] + (radii[1] if len(radii) > 1 else radii[0])
    # Two bodies closing head-on: their relative step is the sum of the two fastest.
    top = sorted(speeds, reverse=True)
    closing = top[0] + (top[1] if len(top) > 1 else 0.0)
    ratio = closing * w.dt / (0.5 * thinnest)
    if not math.isfinite(ratio) or ratio > 64:
        raise WorldError(
            f"dt: {w.dt:g} is too long for these speeds and radii (more than 64 substeps "
            "would be needed); make it shorter")
    need = max(1, math.ceil(ratio))
    notes = list(w.notes)
    if asked is None:
        n = need
        if n > 1:
            notes.append(f"substeps: {n} physics steps per dt, so no body can pass through another")
    else:
        n = int(asked)
        if n < need:
            raise WorldError(
                f"substeps: {n} lets bodies pass through each other in one step "
                f"(closing speed {closing:g} * dt {w.dt:g}); use >= {need} or leave it out"
            )
    if n > 64:
        raise WorldError(
            f"dt: {w.dt:g} is too long for these speeds and radii ({n} substeps); make it shorter"
        )
    return dataclasses.replace(w, substeps=n, notes=tuple(notes))


def check_periodic(w: World) -> None:
    """A torus the engine can run: non-empty intervals wider than four radii, bounds that
    agree with them, circles only, every start inside."""
    if w.periodic is None:
        return
    r = max([a.radius for a in w.agents] + [o.radius or 0.0 for o in w.obstacles])
    for axis, (lo, hi) in w.periodic.items():
        d = "xy".index(axis)
        if not lo < hi:
            raise WorldError(f"periodic.{axis}: the interval [{lo:g}, {hi:g}] is empty "
                             "(give [low, high] with low < high)")
        if hi - lo <= 4 * r:
            raise WorldError(f"periodic.{axis}: the period {hi - lo:g} must be more than four "
                             f"times the largest radius ({r:g})")
        if w.bounds is not None and (w.bounds[0][d], w.bounds[1][d]) != (lo, hi):
            raise WorldError(f"bounds: on the periodic axis {axis} they must equal "
                             f"periodic.{axis} [{lo:g}, {hi:g}] (or leave bounds out)")
        for kind, items, key in (("agents", w.agents, "start"),
                                 ("obstacles", w.obstacles, "position")):
            for n, it in enumerate(items):
                if not lo <= getattr(it, key)[d] < hi:
                    raise WorldError(f"{kind}[{n}].{key}: outside periodic.{axis} "
                                     f"[{lo:g}, {hi:g})")
    if w.lidar is not None:
        raise WorldError("lidar: not supported in a periodic world (its rays do not cross "
                         "the seam)")
    for n, o in enumerate(w.obstacles):
        if o.shape != "circle":
            raise WorldError(f"obstacles[{n}].shape: a periodic world takes circle obstacles "
                             "only (walls along a periodic axis: use bounds)")
        if o.waypoints is not None:
            raise WorldError(f"obstacles[{n}].waypoints: not supported in a periodic world "
                             "(give a velocity, or a behavior)")
