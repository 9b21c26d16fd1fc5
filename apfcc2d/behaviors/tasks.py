"""Tasks: what an agent (``agents[].task``) or a pedestrian (``obstacles[].behavior.task``)
goes for, declared once for both, and the vectorised state machine that runs them.

The meanings follow navground's tasks (navground_sim/src/tasks/waypoints.cpp and
direction.cpp):

- ``waypoints``: the points in turn, each reached on ARRIVAL within ``tolerance`` (not on
  sight, as a route advances); with ``loop`` the first point follows the last, so the task
  never ends. ``wait`` seconds are spent standing at each point reached before heading
  for the next (navground waits *before* each leg instead, so also at the start and never
  at the last point; here nothing is waited at the start nor at a final point).
- ``random``: targets drawn uniformly in ``region`` from the run's seed, one after the
  other (navground's ``random`` picks the next point among its waypoints instead);
  ``count`` targets, or endless.
- ``direction``: keep going along ``direction`` (navground's DirectionTask); never ends.

A *leg* ends when a target is reached (``reached``); a task that ends logs ``done``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

_PT = {"type": "array", "items": {"type": "number", "minimum": -1e6, "maximum": 1e6},
       "minItems": 2, "maxItems": 2}
_NONNEG = {"type": "number", "minimum": 0, "maximum": 1e6}
_TOL = {"type": ["number", "null"], "exclusiveMinimum": 0, "maximum": 1e6}
_WAIT = {"type": ["number", "array"], "minimum": 0, "maximum": 1e6, "items": _NONNEG}
_REGION = {"type": "object", "required": ["min", "max"], "additionalProperties": False,
           "properties": {"min": _PT, "max": _PT}}

#: type: {key: (default, JSON Schema, meaning)}; None as default: required
KEYS: dict[str, dict[str, tuple[Any, dict[str, Any], str]]] = {
    "waypoints": {
        "points": (None, {"type": "array", "items": _PT, "minItems": 1},
                   "the targets [[x, y], ...], in turn (m)"),
        "loop": (False, {"type": "boolean"}, "after the last point, head for the first "
                 "again: the task never ends"),
        "tolerance": (None, _TOL, "a point is reached within this distance (m; null: the "
                      "body's goal tolerance)"),
        "wait": (0.0, _WAIT, "seconds to stand at each point reached before heading for "
                 "the next: one number, or one per point"),
    },
    "random": {
        "region": (None, _REGION, "`{min: [x, y], max: [x, y]}`: targets are drawn "
                   "uniformly in this box from the run's seed"),
        "count": (None, {"type": ["integer", "null"], "minimum": 1, "maximum": 1000000},
                  "how many targets, then the task ends (null: endless)"),
        "tolerance": (None, _TOL, "a target is reached within this distance (m; null: the "
                      "body's goal tolerance)"),
        "wait": (0.0, _NONNEG, "seconds to stand at each target reached"),
    },
    "direction": {
        "direction": (None, _PT, "keep going along this [dx, dy] (any length but 0); the "
                      "task never ends"),
    },
}
TYPES = tuple(KEYS)
#: a direction task steers toward a point this far ahead (beyond every planner's
#: attraction range, so the pull is the full one), and in a periodic world within
#: 0.4 of the shortest period (so the point's nearest image stays ahead)
AHEAD = 20.0


def ahead_in(period) -> float:
    """How far ahead a direction task's point lies in a world of these periods (0: an
    open axis)."""
    p = [float(x) for x in (period if period is not None else ()) if x > 0]
    return min([AHEAD] + [0.4 * x for x in p])


def task_schema() -> dict[str, Any]:
    """JSON Schema of a ``task`` block (or null)."""
    branches = []
    for name, keys in KEYS.items():
        props = {"type": {"const": name}, **{k: dict(s, description=d)
                                             for k, (_, s, d) in keys.items()}}
        branches.append({"if": {"properties": {"type": {"const": name}}},
                         "then": {"properties": props, "additionalProperties": False,
                                  "required": [k for k, (v, _, _) in keys.items()
                                               if v is None and k not in ("tolerance",
                                                                          "count")]}})
    return {"type": ["object", "null"], "required": ["type"],
            "properties": {"type": {"enum": list(TYPES)}}, "allOf": branches}


def task_problem(task: Mapping[str, Any]) -> str | None:
    """What the schema cannot say about a task block ("key: problem"), or None."""
    t = task["type"]
    if t == "waypoints" and isinstance(task.get("wait"), list) and \
            len(task["wait"]) != len(task["points"]):
        return f"wait: give one number, or one per point ({len(task['points'])})"
    if t == "random" and not all(a < b for a, b in zip(task["region"]["min"],
                                                       task["region"]["max"], strict=True)):
        return "region: min must be below max on both axes"
    if t == "direction" and not any(task["direction"]):
        return "direction: must not be [0, 0]"
    return None


def endless(task: Mapping[str, Any] | None) -> bool:
    """A task that never ends (so its body never arrives): a loop, a direction, a random
    task without ``count``."""
    if task is None:
        return False
    return bool(task["type"] == "direction" or task.get("loop")
                or (task["type"] == "random" and task.get("count") is None))


def final_point(task: Mapping[str, Any], start: Sequence[float]) -> tuple[float, float]:
    """A goal for a body whose file gives only a task: the last point, the region's
    centre, or one metre along the direction."""
    if task["type"] == "waypoints":
        p = task["points"][-1]
    elif task["type"] == "random":
        lo, hi = task["region"]["min"], task["region"]["max"]
        p = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2]
    else:
        d = np.asarray(task["direction"], float)
        p = np.asarray(start, float) + d / np.hypot(*d)
    return (float(p[0]), float(p[1]))


class TaskTable:
    """The tasks of k bodies as arrays; ``update`` once per step, no loop over bodies.

    ``target`` is each body's goal for its planner (or behaviour) this step, ``dist`` the
    distance its progress is measured by (to the target; along a direction, minus the way
    gone), ``done`` whether its task ended."""

    KIND = {"waypoints": 1, "random": 2, "direction": 3}

    def __init__(self, tasks: Sequence[Mapping[str, Any] | None], tolerance: np.ndarray,
                 start: np.ndarray, seed: int, salt: int) -> None:
        k = len(tasks)
        self.k = k
        self.has = np.array([t is not None for t in tasks], bool)
        self.kind = np.array([0 if t is None else self.KIND[t["type"]] for t in tasks],
                             np.intp)
        P = max([len(t["points"]) for t in tasks if t and t["type"] == "waypoints"] or [1])
        self.points = np.zeros((k, P, 2))
        self.wait = np.zeros((k, P))
        self.count = np.ones(k, np.intp)  # points of a waypoints task; draws of a random one
        self.lo, self.hi, self.dirn = np.zeros((k, 2)), np.zeros((k, 2)), np.zeros((k, 2))
        self.tol = np.asarray(tolerance, float).copy()
        self.loop = np.zeros(k, bool)
        for r, t in enumerate(tasks):  # set-up only
            if t is not None:
                self._set(r, t)
        self.at = np.zeros(k, np.intp)  # waypoint index / targets drawn so far - 1
        self.rng = np.random.default_rng([int(seed), 22, int(salt)])
        self.target = np.asarray(start, float).copy()
        self.target[self.kind == 1] = self.points[self.kind == 1, 0]
        self._draw(self.kind == 2)
        self.done = np.zeros(k, bool)
        self.until = np.full(k, -np.inf)  # standing at a reached target until then
        self.waiting = np.zeros(k, bool)
        self.along = np.zeros(k)  # way gone along the direction (m)
        self.legs = np.zeros(k, np.int64)
        self.leg_from = np.zeros(k)  # when the current leg began (s)
        self.leg_sum = np.zeros(k)  # summed leg durations (s)
        self.dist = np.zeros(k)
        self.renew = np.zeros(k, bool)  # target changed or standing: progress restarts

    def _set(self, r: int, t: Mapping[str, Any]) -> None:
        if t.get("tolerance") is not None:
            self.tol[r] = float(t["tolerance"])
        if t["type"] == "waypoints":
            pts = t["points"]
            self.points[r, : len(pts)] = pts
            self.count[r] = len(pts)
            w = t.get("wait", 0.0)
            self.wait[r, : len(pts)] = w
            self.loop[r] = bool(t.get("loop", False))
        elif t["type"] == "random":
            self.lo[r], self.hi[r] = t["region"]["min"], t["region"]["max"]
            self.wait[r] = float(t.get("wait", 0.0))
            c = t.get("count")
            self.count[r] = 0 if c is None else int(c)  # 0: endless
        else:
            d = np.asarray(t["direction"], float)
            self.dirn[r] = d / np.hypot(*d)

    def _draw(self, who: np.ndarray) -> None:
        if who.any():
            u = self.rng.random((int(who.sum()), 2))
            self.target[who] = self.lo[who] + u * (self.hi[who] - self.lo[who])

    def update(self, pos: np.ndarray, vel: np.ndarray, t: float, dt: float,
               image=None, ahead: float = AHEAD) -> tuple[np.ndarray, ...]:
        """Advance every task to time t, given positions and velocities (``image``: a
        periodic world's shortest image of a displacement); returns this step's events as
        arrays (row, kind 0 reached / 1 done, index, x, y, leg time)."""
        rows = np.arange(self.k)
        go = (self.kind == 1) | (self.kind == 2)
        d = np.hypot(*(pos - self.target if image is None else image(pos - self.target)).T)
        reached = go & ~self.done & ~self.waiting & (d <= self.tol)
        leg = t - self.leg_from
        self.legs += reached
        self.leg_sum += np.where(reached, leg, 0.0)
        last = np.where(self.kind == 1, self.at + 1 >= self.count,
                        (self.count > 0) & (self.at + 1 >= self.count)) & ~self.loop
        finish = reached & last
        self.done |= finish
        start_wait = reached & ~finish
        self.until = np.where(start_wait, t + self.wait[rows, np.minimum(
            self.at, self.wait.shape[1] - 1)], self.until)
        self.waiting |= start_wait
        ready = self.waiting & (t >= self.until - 1e-9)
        ev_rows = np.flatnonzero(reached)
        events = (ev_rows, finish[ev_rows].astype(np.int8), self.at[ev_rows].copy(),
                  self.target[ev_rows, 0].copy(), self.target[ev_rows, 1].copy(),
                  leg[ev_rows])
        if ready.any():
            self.at = np.where(ready, np.where(self.kind == 1, (self.at + 1) % np.maximum(
                self.count, 1), self.at + 1), self.at)
            wp = ready & (self.kind == 1)
            self.target[wp] = self.points[wp, self.at[wp]]
            self._draw(ready & (self.kind == 2))
            self.waiting &= ~ready
            self.leg_from = np.where(ready, t, self.leg_from)
        dirs = self.kind == 3
        self.along += np.where(dirs, (vel * self.dirn).sum(1) * dt, 0.0)
        self.target[dirs] = pos[dirs] + ahead * self.dirn[dirs]
        e = pos - self.target if image is None else image(pos - self.target)
        self.dist = np.where(dirs, -self.along, np.hypot(*e.T))
        self.renew = ready | self.waiting
        return events
