"""The world's bounds in the union escape: they stand, so a candidate is scored against them
as against a standing body (horizon ``horizon_standing``), and the step guard keeps it off
them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from apfcc2d import npfast as npf
from apfcc2d.planners.contract import PlannerInput


def distance_until(ttc: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """How far an agent travels at ``speed`` before the collision (inf: none ahead)."""
    finite = np.isfinite(ttc)
    return npf.where(finite, npf.where(finite, ttc, 0.0) * speed, np.inf)


#: the inward normals of the bounds' four sides, in ``wall_gaps``' order (never written)
INWARD = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def wall_gaps(inp: PlannerInput, radius: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(n, 4) gaps to the bounds' four sides from each agent's surface (or from ``radius``
    off its centre) and (4, 2) their inward normals."""
    lo, hi = inp.bounds
    x, y = inp.q[:, 0], inp.q[:, 1]
    gaps = np.empty((inp.n, 4))  # filled in place: np.stack costs more than the arithmetic
    np.subtract(x, lo[0], out=gaps[:, 0])
    np.subtract(hi[0], x, out=gaps[:, 1])
    np.subtract(y, lo[1], out=gaps[:, 2])
    np.subtract(hi[1], y, out=gaps[:, 3])
    gaps -= (inp.radius if radius is None else radius)[:, None]
    return gaps, INWARD


#: the candidates' axis each side's speed is read from, and its sign (``toward_walls``;
#: never written)
_AXIS = np.array([0, 0, 1, 1])
_SIGN = np.array([-1.0, 1.0, -1.0, 1.0])


def toward_walls(cand: np.ndarray) -> np.ndarray:
    """(n, K, 4) each candidate's speed toward each side, -(c . inward): the normals are
    axes, so the product is a copy of -x, x, -y, y, made by one gather and one product
    (-1.0 * x is -x bit for bit; up to the sign of a zero, which no comparison or clamp
    below sees)."""
    return np.multiply(cand[..., _AXIS], _SIGN)


def wall_horizon(p: Mapping[str, Any]) -> float:
    """``horizon_walls``, else ``horizon_standing``, else ``horizon`` (s)."""
    for key in ("horizon_walls", "horizon_standing", "horizon"):
        if p.get(key) is not None:
            return float(p[key])
    raise KeyError("horizon")


def _far(gaps: np.ndarray, cand: np.ndarray, p: Mapping[str, Any], dt: float) -> bool:
    """Whether every candidate is too far from every side for any urgency or guard hit,
    so that ``wall_costs`` is zeros (the same bits: each urgency is max(0, negative)): a
    speed toward a side is at most the largest |component| c, and ttc divides by at least
    1e-12, so a room of at least max(c, 1e-12) ``wall_horizon`` gives ttc >= the horizon
    (rounding is monotone; 1e-9 covers the product's), and a gap of at least c dt no hit.
    Most steps of most agents are."""
    if not gaps.size:
        return True
    c = float(np.maximum.reduce(np.abs(cand), axis=None))  # .max()'s, unwrapped
    least = float(np.minimum.reduce(gaps, axis=None))
    return (least - float(p["margin"]) > max(c, 1e-12) * wall_horizon(p) * (1 + 1e-9)
            and least > c * dt * (1 + 1e-9))


def wall_costs(inp: PlannerInput, cand: np.ndarray, p: Mapping[str, Any], guard: bool,
               gaps: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(n, K) urgency and step-guard hits of the candidates against the bounds, which stand
    (horizon ``horizon_walls``): an escape must not drive the agent into a wall. ``gaps``:
    ``wall_gaps``' of these agents, if the caller has them (a step asks twice)."""
    if inp.bounds is None or not p["walls"]:
        z = np.zeros(cand.shape[:2])
        return z, z.astype(bool)
    if gaps is None:
        gaps = wall_gaps(inp)[0]
    if _far(gaps, cand, p, inp.dt if guard else 0.0):
        return np.zeros(cand.shape[:2]), np.zeros(cand.shape[:2], bool)
    toward = toward_walls(cand)  # speed toward each wall
    hit = _hits(toward, gaps, inp.dt) if guard else np.zeros(cand.shape[:2], bool)
    return _urgency(inp, cand, toward, gaps, p), hit


def guarded(bad: np.ndarray, wall_bad: np.ndarray, every: np.ndarray | None = None
            ) -> np.ndarray:
    """(n, K) the candidates the step guard rules out: those that fail it, unless every
    one of the agent's does (a body may close in whatever the agent does); even then those
    that cross a wall (``wall_bad``: the bounds, and bodies that stand for good), unless
    every one does (walls stand: standing still crosses none, so a crowd pressing in never
    buys a step into a wall)."""
    if every is None:  # (n,): the caller's, if it has it (.all's reduce, unwrapped)
        every = np.logical_and.reduce(bad, axis=1)
    if not npf.count_nonzero(every):
        return bad
    return npf.where(every[:, None], wall_bad & ~wall_bad.all(axis=1, keepdims=True), bad)


def _hits(toward: np.ndarray, gaps: np.ndarray, dt: float) -> np.ndarray:
    """(n, K) the candidates that cross a side's gap within dt (the step guard)."""
    return np.logical_or.reduce(toward * dt > gaps[:, None, :], axis=2)  # .any's, unwrapped


def _urgency(inp: PlannerInput, cand: np.ndarray, toward: np.ndarray, gaps: np.ndarray,
             p: Mapping[str, Any]) -> np.ndarray:
    """(n, K) the sides' urgencies of the candidates (their speeds ``toward`` the sides),
    summed or the largest (``ttc_aggregate``)."""
    room = gaps[:, None, :] - float(p["margin"])
    ttc = npf.where(toward > 0, np.maximum(room, 0.0) / np.maximum(toward, 1e-12), np.inf)
    if p["goal_aware"]:  # a goal near a wall comes first: on the way there the wall is moot
        ttc = _goal_first(inp, cand, ttc)
    u = np.maximum(ttc, 1e-6, out=ttc)  # 0 + max(0, 1 / ttc - 1 / hs), in place
    np.divide(1.0, u, out=u)
    u -= 1.0 / wall_horizon(p)
    np.maximum(0.0, u, out=u)
    return np.add.reduce(u, axis=2) if p["ttc_aggregate"] == "sum" else np.maximum.reduce(
        u, axis=2)


def _goal_first(inp: PlannerInput, cand: np.ndarray, ttc: np.ndarray) -> np.ndarray:
    """``goal_aware``: no time to collision with a side the candidate reaches its goal
    before, unless the agent is there already (parked: walls count again; a step whose
    agents are all parked keeps every ttc, the where's own answer)."""
    e = inp.goal - inp.q
    to_goal = np.hypot(e[:, 0], e[:, 1])
    parked = to_goal <= 0.5 * inp.radius
    if npf.count_nonzero(parked) == len(parked):
        return ttc
    travel = distance_until(ttc, np.hypot(cand[..., 0], cand[..., 1])[..., None])
    moot = (to_goal[:, None, None] <= travel) & ~parked[:, None, None]
    return npf.where(moot, np.inf, ttc)


def _beyond(gaps: np.ndarray, toward: np.ndarray, p: Mapping[str, Any]) -> bool:
    """Whether every candidate's room to every side exceeds what its speed toward that
    side (at least 1e-12, as ``_urgency``'s divisor) covers within ``wall_horizon``, so
    every urgency is 0 (exactly: ttc = room / speed >= the horizon, rounding is monotone
    and 1e-9 covers the products' own; the goal only makes a ttc longer)."""
    reach = np.maximum(toward, 1e-12)
    reach *= wall_horizon(p) * (1 + 1e-9)
    room = gaps[:, None, :] - float(p["margin"])
    return int(npf.count_nonzero(room > reach)) == reach.size


def wall_hot(inp: PlannerInput, v_apf: np.ndarray, p: Mapping[str, Any], guard: bool,
             gaps: np.ndarray | None = None) -> np.ndarray:
    """(n,) agents whose v_apf the bounds make urgent or stop (all, unless
    ``threat_only``): they are scored even with no body near (``gaps``: as ``wall_costs``).
    Mostly no side is within v_apf's horizon (``_far``, ``_beyond``): then the step
    guard's hits alone."""
    if not p["threat_only"]:  # every agent is scored: the bounds decide nothing here
        return np.ones(inp.n, bool)
    if inp.bounds is None or not p["walls"]:
        return np.zeros(inp.n, bool)
    if gaps is None:
        gaps = wall_gaps(inp)[0]
    c = v_apf[:, None, :]
    if _far(gaps, c, p, inp.dt if guard else 0.0):
        return np.zeros(inp.n, bool)
    toward = toward_walls(c)
    hit = _hits(toward, gaps, inp.dt)[:, 0] if guard else np.zeros(inp.n, bool)
    if _beyond(gaps, toward, p):
        return hit
    return (_urgency(inp, c, toward, gaps, p)[:, 0] > 0) | hit
